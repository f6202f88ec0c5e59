# Equivalent mutants: changes no test can detect because the behaviour stays the same.
# One entry per mutant, excluded from the score by bench/mutation.py only while the
# mutant still changes the line given here:
#   module.function__mutmut_N:
#     line: the mutated line exactly as `mutmut show` prints it (the '+' side)
#     reason: why no behaviour can tell it from the original
phri_tools.metrics.x_axis_metrics__mutmut_37:
  line: "corr = float(np.mean((e + e.mean()) * (t - t.mean())) / spread) if spread > 0 else np.nan"
  reason: >-
    The deviations of the truth sum to zero, so adding the constant 2 mean(e) to the
    estimate's deviations adds 2 mean(e) * mean(t - mean(t)) = 0 to the covariance: the same
    correlation up to rounding (the tests compare to 1e-12).
