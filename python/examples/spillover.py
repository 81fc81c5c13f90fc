"""Scenario 1 over 400 s: the paper's design beside the gain-floor remedy.

The paper's PFC is designed on the reduced model P_r (n_r = 5). On the full-order shaft the
loop needs k > k*_full, but lambda-tracking settles far below it: shaft modes above the
design band grow slowly (spillover). The remedy starts the adaptive gain at
1.2 * k*_full (the scenario key ``controller.gain_floor``).

    python python/examples/spillover.py [OUT.png]
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import pfclab  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "spillover.png"

paper = pfclab.Scenario.load("scenario1-long")
remedy = paper.copy()
remedy.name = "scenario1-long, gain floor"
remedy.controller.gain_floor = 1.2

k_star = pfclab.analyze(paper).thresholds.k_star_full
runs = [(paper, pfclab.run(paper)[0]), (remedy, pfclab.run(remedy)[0])]

fig, axes = plt.subplots(3, 2, figsize=(13, 8.5), sharex=True, sharey="row")
for col, (s, c) in enumerate(runs):
    title = "paper's design (k(0) = k0)" if col == 0 else f"remedy: k(0) = {s.controller.gain_floor} k*_full"
    ax = axes[0, col]
    ax.plot(c.t, c.omega_0, lw=0.6, color="tab:blue", label=r"$\dot\varphi_0$ (motor)")
    ax.plot(c.t, c.ytilde, lw=0.6, color="tab:red", label=r"$\tilde y = \dot\varphi_0 + F u$")
    ax.plot(c.t, c.r, lw=1.0, color="black", ls="--", label="r")
    ax.set_title(f"{title}\nverdict: {c.verdict.word}", fontsize=10)
    ax.set_ylabel("speed [rad/s]")
    ax.legend(loc="upper right", fontsize=8)
    axes[1, col].plot(c.t, c.omega_L, lw=0.6, color="tab:green")
    axes[1, col].set_ylabel(r"$\dot\varphi_L$ (load) [rad/s]")
    ax = axes[2, col]
    ax.plot(c.t, c.k, color="tab:purple", label="k(t)")
    ax.axhline(k_star, color="gray", ls=":", label=f"k*_full = {k_star:.4g} (the analysis)")
    ax.set_yscale("log")
    ax.set_ylabel("k [N m s/rad]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="lower right", fontsize=8)
    print(f"{s.name}: {c.verdict.word}, k_final = {c.k_final:.4g} (k*_full = {k_star:.4g})")
    print(f"  {c.verdict.text}")
fig.suptitle("Scenario 1 over 400 s on the full-order shaft (n = 100)")
fig.tight_layout()
fig.savefig(out, dpi=110)
print(f"figure written to {out}")
