"""The settings of `dfid paper` that its runs (:mod:`.paper`) and its report (:mod:`.paper_report`) share:
the paper's quoted figures, the case-2 intervals and baseline, the plants and the step probes.
"""

#: the paper's iteration counts to -40 dB, keyed (case, plant, method family) — quotations
PAPER_FIGURES = {
    ("1", "nonlinear", "pt-fxlms"): 9,
    ("1", "nonlinear", "conventional"): 22,
    ("1", "linear", "pt-fxlms"): 11,
    ("1", "linear", "conventional"): 6,
    ("2", "nonlinear", "pt-fxlms"): 9,
}
#: the paper's raw PT-Fx-LMS step (a quotation; it has no portable units)
PAPER_MU = 4.8e-9
INTERVALS = [(5.0, 7.0), (12.0, 15.0)]
Y_B = -0.05
PLANTS = (("nonlinear", False), ("linear", True))
#: the column of the results table with the iteration count (its name is part of results.csv)
ITERATIONS_COLUMN = "iterations_to_-40dB"
#: normalized PT-Fx-LMS steps just inside and just outside the stability bound μₙ < 2
STEP_PROBES = (1.9, 2.1)
STEP_PROBE_ITERATIONS = 60
