# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: an alias as the second body (issue 9 #11)
name: bad_example
bodies:
  - &b {name: J1, inertia_kgm2: 1}
  - *b
