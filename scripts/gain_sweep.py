"""Tracking error of the 1 kHz sampled network controller against the feedback gain K.

Run: python scripts/gain_sweep.py   (about 30 s). Prints one line per (scenario, K).
"""

from stewart_dnn import simulate

GAINS = (0.0, 5.0, 20.0, 50.0, 200.0, 1000.0)

print(f"{'scenario':9s} {'K (1/s)':>8s} {'K dt':>6s} {'max err after 0.1 s (m)':>24s} "
      f"{'max|tau|/eta':>12s}")
for name in ("circle", "square"):
    for k in GAINS:
        m = simulate(name, mode="sampled", solver="dnn", gain=k, duration=1.0,
                     compare_exact=False).metrics
        print(f"{name:9s} {k:8g} {k * 1e-3:6.3f} {m['max_error_after_transient_m']:24.3g} "
              f"{m['max_abs_tau'] / m['eta']:12.3f}")
