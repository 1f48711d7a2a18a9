"""Wall time of mlsph.stencil (neighbour list and order-2 stencils) plus one gradient on a
160 000-point 2D cloud, best of five, against the Rust library path
(`cargo run --release --example stencil_timing -- CLOUD.csv` on the same cloud, which this
script writes): `python python/examples/timing.py [CLOUD.csv]`."""

import sys
import time

import numpy as np

import mlsph

n = 400
rng = np.random.default_rng(1)
g = (np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) + 0.5) / n
pts = g + rng.uniform(-0.25, 0.25, g.shape) / n
u = np.sin(np.pi * pts[:, 0]) * np.cos(np.pi * pts[:, 1])
if len(sys.argv) > 1:
    with open(sys.argv[1], "w") as f:
        f.write("x,y,u\n")
        for (x, y), v in zip(pts, u):
            f.write(f"{x:.17g},{y:.17g},{v:.17g}\n")
best = [np.inf, np.inf]
for _ in range(5):
    t0 = time.perf_counter()
    st = mlsph.stencil(pts, order=2)
    t1 = time.perf_counter()
    grad = st.gradient(u)
    t2 = time.perf_counter()
    best = [min(best[0], t1 - t0), min(best[1], t2 - t1)]
    del st, grad  # as the Rust loop drops its stencil before the next build
print(f"python: {len(pts)} points: build {best[0]:.3f} s, gradient {best[1]:.4f} s, total {sum(best):.3f} s (best of 5)")
