"""Error of the mlsph operators against h, notebook style: run it cell by cell or as a script
(`python python/examples/error_vs_h.py`). Plots with matplotlib if it is installed (to
error_vs_h.png), and prints the table and the fitted rates in any case.

Theory on irregular points with h/dp fixed: the order-2 gradient converges at rate 2, the
order-2 Laplacian at rate 1, the order-1 gradient at rate 1.
"""

# %% A jittered cloud of the unit square and a smooth field with known derivatives.
import numpy as np

import mlsph


def jittered(n, seed=0):
    rng = np.random.default_rng(seed)
    g = (np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) + 0.5) / n
    return g + rng.uniform(-0.25, 0.25, g.shape) / n


def field(p):
    x, y = p[:, 0], p[:, 1]
    u = np.sin(np.pi * x) * np.cos(np.pi * y)
    grad = np.pi * np.stack([np.cos(np.pi * x) * np.cos(np.pi * y), -np.sin(np.pi * x) * np.sin(np.pi * y)], 1)
    return u, grad, -2 * np.pi**2 * u


# %% Errors at four resolutions, in the interior (farther than the support 2 h_mls from the edge).
rows = []
for n in [20, 40, 80, 160]:
    p = jittered(n)
    u, grad, lap = field(p)
    s2, s1 = mlsph.stencil(p, order=2), mlsph.stencil(p, order=1)
    inner = np.min(np.minimum(p, 1 - p), axis=1) > 2 * s2.support
    err = lambda a, b: np.sqrt(np.mean(np.sum(np.atleast_2d((a - b).T).T ** 2, axis=-1)[inner]))
    rows.append((s2.support, err(s2.gradient(u), grad), err(s2.laplacian(u), lap), err(s1.gradient(u), grad)))
rows = np.array(rows)
names = ["order-2 gradient", "order-2 Laplacian", "order-1 gradient"]
print("h_mls      " + "  ".join(f"{n:>18}" for n in names))
for r in rows:
    print(f"{r[0]:.5f}  " + "  ".join(f"{e:18.3e}" for e in r[1:]))
rates = [np.polyfit(np.log(rows[:, 0]), np.log(rows[:, k]), 1)[0] for k in (1, 2, 3)]
print("rates      " + "  ".join(f"{r:18.2f}" for r in rates))

# %% The plot, if matplotlib is there.
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot (pip install matplotlib)")
else:
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for k, (name, rate) in enumerate(zip(names, rates), start=1):
        ax.loglog(rows[:, 0], rows[:, k], "o-", label=f"{name} (rate {rate:.2f})")
    ax.set_xlabel("h_mls")
    ax.set_ylabel("RMS error, interior")
    ax.legend()
    fig.tight_layout()
    fig.savefig("error_vs_h.png", dpi=120)
    print("wrote error_vs_h.png")
