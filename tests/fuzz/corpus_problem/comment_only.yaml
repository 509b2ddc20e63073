# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: only comments, no document
