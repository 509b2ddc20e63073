# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: an alias used as a key (issue 9 #11)
name: bad_example
bodies:
  - {name: &k J1, inertia_kgm2: 1, *k : 2}
