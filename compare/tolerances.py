"""Every tolerance of the validation verdicts, with the reason for its size.

A verdict asks: does the paper's formula agree with the full contact model *to within what the
contact model itself can resolve*? So each tolerance is the cross-check's own resolution, measured
on the MuJoCo model (contact compliance, solver settings, signal processing), never the size of
the disagreement being judged.
"""

# Eq. (5) family, errors as a fraction of Ns. MuJoCo reproduces the static loads to 4e-8 Ns
# (docs/mujoco_convergence.md), and when *all* rigid-body effects are put into the balance (5-ext)
# its normal forces follow it to 0.02 % of Ns rms and 0.27 % at most (step-steer: the
# Savitzky-Golay derivative of Omega smears the voltage step over its 80 ms window; s-curve:
# 0.03 %). The tolerances are 10x the rms floor and about 2x the max floor.
EQ5_RMS_TOL = 0.002
EQ5_MAX_TOL = 0.005

# Onset ratios (predicted V|Omega| over MuJoCo's observed one), allowed |ratio - 1|. The ramps are
# quasi-static to 0.5 % of Ns (compare.ramp), slip is detected when a contact point's slip speed
# exceeds 0.02 m/s for 10 ms and lift-off when N < 1 % Ns for 5 ms (mujoco_model.settings); on the
# slowest ramp that delays the observed V|Omega| by well under 1 %; soft-contact creep below the
# threshold shifts it by a few per cent at most. 5 % covers these together.
ONSET_RATIO_TOL = 0.05
