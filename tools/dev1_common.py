# SPDX-License-Identifier: MIT
"""What the dev1 scripts (tools/dev1_*.py) share: their command line and atomic writes."""
import os
import sys


def parse_options(argv, defaults, doc, script):
    """--key value options over `defaults` (a flag has the default False); --help prints doc."""
    opts = dict(defaults)
    i = 1
    while i < len(argv):
        a = argv[i]
        if a in ("-h", "--help"):
            print(doc)
            sys.exit(0)
        if a in opts and opts[a] is False:
            opts[a] = True
        elif a in opts and i + 1 < len(argv):
            opts[a] = argv[i + 1]
            i += 1
        else:
            sys.exit(f"{script}: unknown or incomplete option '{a}' (see --help)")
        i += 1
    return opts


def write_atomic(path, text):
    """Writes text to path through a temporary file: a reader never sees half of it."""
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)
