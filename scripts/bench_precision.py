"""One training step of the NL2 network (Fig. 2.4, 117,322 weights) on a 16,384-window batch, with the
backward products in float32 and in bfloat16 (``train.backward_precision``), on one torch thread (the
stages' ``threads: 1``): which precision is faster on this CPU.  bfloat16 pays only where the CPU has it
natively (AVX512-BF16, AMX); elsewhere torch emulates it.

    .venv/bin/python scripts/bench_precision.py [steps]
"""

from __future__ import annotations

import platform
import statistics
import sys
import time

import torch

from ddtp.model.ann import CausalMLP
from ddtp.model.mixed_precision import mixed_forward

HIDDEN = [200, 200, 100, 100, 50, 25, 12, 6]
BATCH = 16_384


def step_seconds(precision: str, steps: int) -> float:
    """Median wall time of a forward + backward + Adam step, after two warm-up steps."""
    torch.manual_seed(0)
    net = CausalMLP(200, HIDDEN)
    x, y = torch.randn(BATCH, 200), torch.randn(BATCH)
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    forward = (lambda a: mixed_forward(net, a)) if precision == "bf16" else net  # noqa: E731
    times = []
    for _ in range(steps + 2):
        t0 = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        torch.nn.functional.mse_loss(forward(x), y).backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return statistics.median(times[2:])


def main(argv: list[str]) -> int:
    steps = int(argv[0]) if argv else 8
    torch.set_num_threads(1)
    print(
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}, CPU capability "
        f"{torch.backends.cpu.get_cpu_capability()}, 1 thread, batch {BATCH}, median of {steps} steps"
    )
    res = {p: step_seconds(p, steps) for p in ("fp32", "bf16")}
    for p, s in res.items():
        print(f"  {p}: {s * 1e3:.0f} ms per step, {BATCH / s:,.0f} samples per s")
    print(f"  bf16 / fp32 time: {res['bf16'] / res['fp32']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
