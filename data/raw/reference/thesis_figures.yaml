# The figures of the thesis (thesis.txt beside this file): number -> its kind and caption, transcribed
# (TeX written out in Unicode).  kind: result (a measured or simulated result the pipeline can redraw),
# diagram (a schematic), setup (a photo of the apparatus or the scene).  Read by the `report` stage.
figures:
  '1.1':
    kind: setup
    caption: Panel (a) shows the 2D PMS used as a test case in this thesis. Experimental data from this experimental
      setup is shown in panel (b), where the reference trajectory is optimized such that the output tracks a target
      shape more precisely than the existing controller.
  '1.2':
    kind: setup
    caption: 'A quadcopter flies above a landscape, collecting depth data with a LiDaR scanner and inferring localization
      from a previously mapped set of features. Panel (a): Simulated environment. The surface is a segment of a
      scaled topographic map of the Swiss Alps. The features used for localization are marked as dots located approximately
      on the y = 0 plane. Panel (b): A picture from an experimental flight. The drone is highlighted with an orange
      circle, and one of the features used for localization is highlighted with a blue square.'
  '2.1':
    kind: diagram
    caption: A low-level controller tracks the input trajectory r , producing the output trajectory γ . The deviation
      d(s, γ) measures the distance from γ to the target geometry Ξ as a function of the path progress s . We desire
      that the deviation is smaller than the tolerance μ(s) at all points.
  '2.2':
    kind: result
    caption: The two test cases used. The left panel shows Letters test case, where the target geometry is the contour
      of the letters marked in black. The right panel shows the airfoil test cases. The outline is labeled with
      the leading (L) and trailing (T) edges locations.
  '2.3':
    kind: diagram
    caption: In the first stage optimization (2.8) a minimum time trajectory for tracking the target path Ξ(s) is
      computed. The speed and acceleration profile from the first stage is used to sample the target geometry at
      constant sample rate of 400 Hz, creating a surrogate target discrete time trajectory Ξ̄. In the second stage
      optimization (2.10) nonlinear model is used to find the best input trajectory r to track Ξ̄. The maximum allowable
      acceleration a_max governs the accuracy/trajectory time trade-off. The optimized input trajectory r is given
      to the experimental apparatus.
  '2.4':
    kind: diagram
    caption: Neural network structure. Each layer is fully connected to the next. The input layer has 200 neurons,
      there are 8 hidden layers, with {200, 200, 100, 100, 50, 25, 12, 6} neurons, and the output layer has 1 neuron.
      The activation function of the hidden layers is a LeakyReLU function with slope 0.01, and a bias term. There
      are total of 117322 weights to be adjusted in the training. Two independent networks with identical structure
      were trained, one for each axis.
  '2.5':
    kind: result
    caption: Sample of the data collected to train and test the nonlinear neural network model. Six trajectories
      are shown, five randomly generated and one regular shape (a spiral). The trajectories are contained in the
      workspace 𝒲 , shown in yellow background.
  '2.6':
    kind: result
    caption: Prediction error of the nonlinear model as a function of the maximum acceleration a_max of the input
      trajectory. The error is evaluated for the letters and airfoil test cases. Above 5 m/s² the training data
      do not contain enough information to train the model properly.
  '2.7':
    kind: diagram
    caption: For every point Ξ_k of the target geometry Ξ(s) a local coordinate frame is placed. x^l is tangent
      to the target geometry at Ξ_k and pointing in the direction of increasing s whereas y^l is orthogonal to x^l
      pointing to the port side. α_k is the angle between the global x axis and x^l . The maximum allowed deviation
      μ_k is computed from μ(s). Δs is the path distance between points Ξ_k and Ξ_{k+1} .
  '2.8':
    kind: result
    caption: Letter “r” of the ETH Zürich Logo. Optimized with a_max = 1 m/s², including a detail view of station
      B. Note how the optimized input trajectory significantly deviates from the target geometry near the corner
      in B to compensate for the dynamics of the machine. This leads to significantly smaller error between the
      output and the target geometry compared to using the state-of-practice (non-optimized) input trajectory.
  '2.9':
    kind: result
    caption: A close-up of the trailing edge of the airfoil test case with a_max = 2 m/s². The optimized trajectory
      is able to track the desired geometry more precisely than the baseline, though still not within the 20 µm
      tolerance band. The optimized input trajectory is not constrained by the tolerance band.
  '2.10':
    kind: result
    caption: Top panels show the deviation from the target geometry for the optimized and non-optimized output,
      as well as the optimized input trajectory. The non-optimized input trajectory by construction does not deviate
      from the target geometry. Bottom panels shows the velocity of the optimized and non-optimized outputs projected
      onto the target geometry.
  '2.11':
    kind: result
    caption: Precision-speed trade-off curve for the letters test case. The top panel shows the normalized L_2 deviation
      of the outputs from the target geometry. The bottom panel shows the total time to perform the trajectory and
      the a_max used in optimization. To determine the performance at a given acceleration value, one can use the
      lower panel to determine the time needed to complete the trajectory for a given acceleration, then retrieve
      the deviation for the corresponding time from the top plot.
  '2.12':
    kind: result
    caption: Trajectory time and computation time of the first stage as function of the horizon length using a receding
      horizon strategy. Both times are normalized by the one-shot optimization case, the right-most points where
      the horizon is equal to the number of points used in the discretization N = 128. In this study the tolerance
      band is set to 200 µm.
  '3.1':
    kind: diagram
    caption: A realization of Target, Input, and Output trajectories. The error is the distance between the output
      and the target. In the figure we plot e_i , the error for time step i . This is not to be confused with the
      ILC iteration number k .
  '3.2':
    kind: diagram
    caption: Scheme of the proposed approach. We start with some initial input u_0 . The output is obtained from
      an experiment. The model is used for the gradient F and Hessian H information in the SQP step k , which is
      used for evaluating the next input u(k+1).
  '3.3':
    kind: result
    caption: Simulation results. Output deviation as a function of the iteration number for SQP steps using the
      derivative information from either the LM or NL1 models, evaluated with NL2 as ground truth. The initial condition
      for both series is the target geometry traced at constant velocity. Step size updated with c = 0.5.
  '3.4':
    kind: result
    caption: Simulation results. Output deviation as a function of the iteration number for SQP steps using the
      derivative information from either the LM or NL1 models, evaluated with NL2 as ground truth. Two different
      initialization are provided for each case. The initialization starting with rms = 5250.0 µm is the solution
      of an optimal time problem with dynamics modeled with LM, where the velocity along the path is adjusted, for
      example negotiating intricate features slower and straight segments faster. The initialization starting with
      rms = 32.1 µm takes the optimal time solution as a starting point and solves a global optimization problem
      with dynamics modeled by NL1 and additional constraints on deviation, velocity, and acceleration. Further
      details can be found in [8]. Step size η_k = η₀ k^{-c} with c = 0.5.
  '3.5':
    kind: result
    caption: Simulation results. Output error as a function of time, after 20 ILC steps using the LM, and evaluated
      with NL2.
  '3.6':
    kind: result
    caption: Simulation results. Output error as a function of time, after 20 ILC steps using the NL1, and evaluated
      with NL2.
  '3.7':
    kind: result
    caption: Simulation results. Detail view of trajectories before and after 20 ILC iterations. The figure shows
      a 20 µm band around the target geometry as a visual aid.
  '3.8':
    kind: result
    caption: 'Simulation results: Normalized error (rms) as a function of the iteration number for step size η_k
      = η₀ k^{-c} with the LM, and an initialization with rms = 5250.0 µm.'
  '3.9':
    kind: result
    caption: Simulation results. Output error (rms) after 10 and 50 iterations for different step size rates η_k
      = η₀ k^{-c} with the LM, and an initialization with rms = 5250.0 µm.
  '3.10':
    kind: result
    caption: Output prediction of the NL1 for the x axis. For each point, the input is set to a linear sequence
      u = {l, 2l, …, 80l} m, with l ∈ [1, 1 + 5 × 10⁻⁶] m. The horizontal axis shows the last value of the offset-free
      input vector 80l m. The vertical axis shows the output deviation from the linear least squares fit of the
      model output.
  '3.11':
    kind: result
    caption: Experimental results. ILC steps using gradient information from the LM. Step size rate η_k = η₀ k^{-0.5}.
      The target shape is the letter “r” from the letters test case, performed in 0.783s. The plot shows the evolution
      of the error for different initializations of the reference trajectory as a function of the iteration number.
      The non-optimized case tracks the target shape at constant speed. The first-stage optimization case starts
      from the optimization result as explained in Section 2.4, and the second-stage optimization case from the
      optimization result as explained in Section 2.4. For this test case, it was observed that after nine iterations
      the error varies at a much smaller rate.
  '3.12':
    kind: result
    caption: Experimental results. ILC steps using gradient information from the LM or NL1 gradient models. Step
      size rate η_k = η₀ k^{-0.5}. The target shape is the letter “r” from the letters test case, performed in 0.548
      s.
  '4.1':
    kind: result
    caption: A sample of the scaled topographic data used in simulation. The color circles on the back plane are
      previously mapped visual features used for localization. The drone represented is not to scale.
  '4.2':
    kind: diagram
    caption: An example of the image in the camera plane, showing the detected points P̄_im which are used to infer
      localization.
  '4.3':
    kind: diagram
    caption: The 2D LiDaR measures the distance from the drone to the terrain d_l . The uncertainty in the drone
      position and orientation Σ^x , LiDaR angle Σ^α and measurement distance Σ^{d_l} are propagated to obtain the
      covariance of the measurement Σ^m . Due to features of the terrain some areas might not be visible from current
      pose, marker as the shadow region in the bottom right.
  '4.4':
    kind: result
    caption: The volume slope distribution can be approximated by a normal distribution 𝒩(0, σ_s), and it is a property
      of the material.
  '4.5':
    kind: result
    caption: The left plot shows the ground truth surface height used in simulation. The right plot shows the quality
      of fix q_{pos} as a function of the xy coordinates, for z = 7 m and zero yaw. Overlaid are the trajectories
      of the square wave pattern in solid blue and the greedy algorithm in dashed red. The yellow region on the
      top of the plot indicates constraints in the position coordinates.
  '4.6':
    kind: result
    caption: Simulation results. Uncertainty map and Surface reconstruction with the square wave pattern after 20
      steps (left plot) and 50 steps (right plot).
  '4.7':
    kind: result
    caption: Simulation results. Uncertainty map and Surface reconstruction with the greedy planner after 20 steps
      (left plot) and 50 steps (right plot).
  '4.8':
    kind: result
    caption: Simulation results. Evolution of the volume estimate and its uncertainty along the trajectory. The
      left plot shows the result for the square wave pattern and the right plot for the greedy algorithm.
  '4.9':
    kind: result
    caption: Experimental results. Uncertainty map and surface reconstruction with the square wave pattern. The
      black dots show the position of the drone during the scan.
  '4.10':
    kind: result
    caption: Experimental results. Uncertainty map and surface reconstruction with the greedy planner. The black
      dots show the position of the drone during the scan.
  '4.11':
    kind: result
    caption: Experimental results. Independent surface reconstruction with a camera-based system using SfM provided
      by Tinamu Labs.
  '4.12':
    kind: result
    caption: Experimental results. Histogram of the height difference between the surface reconstructions obtained
      with the square wave pattern and greedy trajectories, and the independent surface reconstruction with a camera-based
      system using SfM provided by Tinamu Labs. The two histograms overlap for the most part, with the overlap represented
      in green. Interpolation is used to obtain points from the grid-based surface model. This data was produce
      with data from the area where 10 ≤ y ≤ 30 (m).
