# Equivalent mutants: changes no test can detect because the behaviour stays the same.
# One entry per mutant, excluded from the score by bench/mutation.py only while the
# mutant still changes the line given here:
#   module.function__mutmut_N:
#     line: the mutated line exactly as `mutmut show` prints it (the '+' side)
#     reason: why no behaviour can tell it from the original
{}
