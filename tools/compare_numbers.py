#!/usr/bin/env python3
"""Compares two files or folders: the text must be the same with every
number equal to a relative tolerance (default 1e-12); other files byte
for byte.

    tools/compare_numbers.py [--rel 1e-12] A B

Numbers are decimal literals (integers, decimals, exponents) found in the
text; everything between them must match exactly. Two numbers a, b agree
when |a - b| <= rel * max(|a|, |b|), or both are below 1e-300 in
magnitude. Exit status: 0 when everything agrees, 1 on a difference, 2 on
a usage error.
"""
import os
import re
import sys

NUM = re.compile(rb"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def agree(a, b, rel):
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    if x == y:
        return True
    m = max(abs(x), abs(y))
    return m < 1e-300 or abs(x - y) <= rel * m


def compare_bytes(a, b, rel):
    """None when they agree, else a short description of the first difference."""
    if a == b:
        return None
    if b"\0" in a or b"\0" in b:
        return "binary files differ"
    ta, tb = NUM.split(a), NUM.split(b)
    na, nb = NUM.findall(a), NUM.findall(b)
    if ta != tb or len(na) != len(nb):
        for i, (x, y) in enumerate(zip(a.splitlines(), b.splitlines())):
            if NUM.split(x) != NUM.split(y) or len(NUM.findall(x)) != len(NUM.findall(y)):
                return f"text differs at line {i + 1}: {x[:120]!r} vs {y[:120]!r}"
        return "text differs (line count)"
    worst = (0.0, None)
    bad = None
    for x, y in zip(na, nb):
        if not agree(x, y, rel):
            bad = (x, y)
            break
        try:
            fx, fy = float(x), float(y)
            m = max(abs(fx), abs(fy))
            if m > 0 and abs(fx - fy) / m > worst[0]:
                worst = (abs(fx - fy) / m, (x, y))
        except ValueError:
            pass
    if bad:
        return f"number {bad[0].decode()} vs {bad[1].decode()} beyond {rel:g} relative"
    return None


def files(root):
    out = []
    for d, _, fs in os.walk(root):
        for f in fs:
            out.append(os.path.relpath(os.path.join(d, f), root))
    return sorted(out)


def main(argv):
    rel = 1e-12
    if len(argv) >= 2 and argv[0] == "--rel":
        rel = float(argv[1])
        argv = argv[2:]
    if len(argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    a, b = argv
    pairs = []
    if os.path.isdir(a) and os.path.isdir(b):
        fa, fb = files(a), files(b)
        if fa != fb:
            print(f"file lists differ: only in {a}: {sorted(set(fa) - set(fb))}, "
                  f"only in {b}: {sorted(set(fb) - set(fa))}")
            return 1
        pairs = [(os.path.join(a, f), os.path.join(b, f), f) for f in fa]
    elif os.path.isfile(a) and os.path.isfile(b):
        pairs = [(a, b, os.path.basename(a))]
    else:
        print(f"not two files or two folders: {a} {b}")
        return 1
    status = 0
    for x, y, name in pairs:
        with open(x, "rb") as fx, open(y, "rb") as fy:
            d = compare_bytes(fx.read(), fy.read(), rel)
        if d:
            print(f"{name}: {d}")
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
