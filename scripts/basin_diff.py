"""Two basin sweeps of the same grid side by side as one map: where both converge, only the first,
only the second, neither (docs/results.md, section 8).

Usage: .venv/bin/python scripts/basin_diff.py A/table.csv B/table.csv OUT.png "label A" "label B"
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402


def load(path):
    rows = list(csv.DictReader(open(path)))
    x, y = [k for k in rows[0] if k.startswith(("plant.", "controller."))][:2]
    return x, y, {(float(r[x]), float(r[y])): r["outcome"] == "converged" for r in rows}


def main():
    a_path, b_path, out, la, lb = sys.argv[1:6]
    xn, yn, a = load(a_path)
    _, _, b = load(b_path)
    xs = sorted({k[0] for k in a})
    ys = sorted({k[1] for k in a})
    grid = [[(a[(x, y)] << 1) | b[(x, y)] for x in xs] for y in ys]
    counts = [sum(row.count(v) for row in grid) for v in range(4)]
    cmap = ListedColormap(["#dddddd", "#2c7bb6", "#d7191c", "#1a9641"])
    fig, ax = plt.subplots(figsize=(7, 5.5))
    ax.imshow(grid, origin="lower", cmap=cmap, vmin=0, vmax=3, aspect="auto",
              extent=[xs[0], xs[-1], ys[0], ys[-1]])
    # the grid's centre: the fixed point the offsets are taken from
    ax.plot([0.5 * (xs[0] + xs[-1])], [0.5 * (ys[0] + ys[-1])], "k+", markersize=14, mew=2)
    names = [f"neither ({counts[0]})", f"{lb} only ({counts[1]})", f"{la} only ({counts[2]})", f"both ({counts[3]})"]
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i)) for i in range(4)]
    handles.append(plt.Line2D([], [], color="k", marker="+", linestyle="", markersize=10, mew=2))
    names.append("the fixed point")
    ax.legend(handles, names, loc="upper right", fontsize=8)
    ax.set_xlabel(f"{xn} (rad/s)")
    ax.set_ylabel(f"{yn} (rad/s)")
    ax.set_title(f"converged after 15 steps: {la} vs {lb}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out, dict(zip(["neither", "b_only", "a_only", "both"], counts)))


if __name__ == "__main__":
    main()
