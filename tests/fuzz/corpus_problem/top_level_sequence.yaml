# SPDX-License-Identifier: MIT
# Bad problem file for tests/test_problem.c: a sequence instead of a mapping
- name: a
- name: b
