#!/usr/bin/python3
"""A campaign from Python: the Python GREEDY (examples/python-allocator/greedy_claim.py) beside HIPC over
B = 1..8 with and without loss, its tables as pandas DataFrames, and the Q(B) curves of `mrtb analyze`
drawn with matplotlib into docs/figures/python-q-of-b.png.

    /usr/bin/python3 examples/python-notebook.py [OUT_FOLDER] [TRIALS]

It imports the package from PYTHONPATH, else from this checkout's build/python (which knows its mrtb
tool), else from python/ (which runs the mrtb on PATH).
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.dirname(here)
try:
    import mrtb
except ImportError:
    built = os.path.join(root, "build", "python")
    sys.path.insert(0, built if os.path.isdir(built) else os.path.join(root, "python"))
    import mrtb
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "runs", "python-notebook")
trials = int(sys.argv[2]) if len(sys.argv) > 2 else 30

campaign = {
    "campaign": "python-vs-hipc",
    "base": {
        "mission": {"grid_size": 19, "robots": 4, "layout": "edge_even"},
        "allocator": {"module": "greedy_claim", "class": "GreedyClaim",
                      "path": os.path.join(here, "python-allocator"), "params": {"tie_break": "random"}},
    },
    "factors": {
        "scenario_sets": [{"name": "t10", "file": os.path.join(root, "configs/scenarios/known_visit_10target_300.csv"),
                           "num_trials": trials}],
        "allocators": ["hipc", "plugin"],
        "bundle_lengths": [1, 2, 3, 5, 8],
        "channels": [{"name": "ideal", "model": "ideal"},
                     {"name": "bernoulli_0.25", "model": "bernoulli", "p": 0.25}],
    },
}
folder = mrtb.campaign(campaign, transport="inproc", out=out)
tables = mrtb.load_campaign(folder)
sp = tables["system_performance"]
print(f"{folder}: {len(sp)} runs")
print(sp.groupby(["algorithm", "comm_model", "bundle_length"])["final_target_completion_time_s"].mean()
        .unstack("bundle_length").round(1).to_string())

q = mrtb.analyze(folder, args=["--no-figures"])["q_values"]
q = q[q.objective == "J_sum"]
fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), sharey=True)
for ax, channel in zip(axes, ["ideal", "loss"]):
    for alg, g in q[q.channel == channel].groupby("allocator"):
        g = g.sort_values("B")
        ax.plot(g.B, g.Q_pct, marker="o", label=alg)
        ax.fill_between(g.B, g.Q_lo, g.Q_hi, alpha=0.2)
    label = q[q.channel == channel].channel_label.iloc[0]
    ax.set_title(f"{label}")
    ax.set_xlabel("bundle length B")
    ax.axhline(0, color="grey", lw=0.8)
    ax.grid(alpha=0.3)
axes[0].set_ylabel("Q(B): % change of mean J_sum from B = 1")
axes[1].legend()
fig.suptitle(f"Q(B): the Python GREEDY beside HIPC ({trials} study trials)")
fig.tight_layout()
png = os.path.join(root, "docs", "figures", "python-q-of-b.png")
fig.savefig(png, dpi=110)
print(f"wrote {png}")
