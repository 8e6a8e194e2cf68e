"""`bench`: speed against error in one run. configs.py (what is measured), truth.py (the independent
float64 ground truth), metrics.py (error measures), timing.py (medians, the floor), run.py (the run),
report.py (table, plot, files)."""
