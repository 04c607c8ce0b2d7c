# NL2: the thesis's ANN (Fig. 2.4), 500 ms of input history at 400 Hz.
name: nl2
history: 200
hidden: [200, 200, 100, 100, 50, 25, 12, 6]
negative_slope: 0.01
rate_hz: 400
