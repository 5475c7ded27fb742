#!/usr/bin/env python3
"""Independent reference values for tests/estimate.rs: the Hodges-Lehmann estimate of
paired differences, its exact interval, and the two-sided Wilcoxon signed-rank p-value,
computed by brute force (every sign pattern enumerated) in plain Python, sharing no code
with src/study/estimate.rs or src/study/stats.rs.

Definitions (docs/model.md, "The paper's conclusions as tests"):
- estimate: the median of the n(n+1)/2 Walsh averages (d_i + d_j)/2, i <= j, every
  difference included (zeros too);
- interval: [W_(k), W_(N+1-k)] for the largest k >= 1 with P(T+ <= k-1) < 0.025, T+ the
  signed-rank statistic of n untied differences under the null (ranks 1..n, each sign
  +/- with probability 1/2); coverage 1 - 2 P(T+ <= k-1);
- p: zeros dropped, |d| ranked with mid-ranks, T+ the sum of the positive differences'
  ranks; twice the smaller of P(T+ >= t) and P(T+ <= t) over every sign pattern of those
  ranks, at most 1.

Run: python3 tests/data/hodges_lehmann.py  (prints the rows tests/estimate.rs pins).
"""
from fractions import Fraction
from itertools import product

CASES = [
    [1.5, -0.5, 2.0, 3.0, 0.0, 2.0, 4.5, -1.0, 2.5, 3.5],
    [0.0, 0.0, 1.0, 1.0, 1.0, -2.0, 3.0, 3.0, 5.0, 8.0, -1.0, 2.0],
    [-3.2, -1.1, -4.0, 0.3, -2.2, -2.2, -0.7],
    [2.0, 2.0, 2.0, 2.0, 2.0, 2.0],
    [1.0, -2.0, 3.0, 4.0],
    [0.25, -1.75, 3.5, -0.5, 2.25, 1.0, -3.0, 0.75, 4.0, -0.25, 1.5],
]


def median(v):
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else (v[n // 2 - 1] + v[n // 2]) / 2


def untied_null_cdf(n, t):
    """P(T+ <= t) for ranks 1..n, by enumeration."""
    hits = sum(1 for signs in product((0, 1), repeat=n)
               if sum(r for r, s in zip(range(1, n + 1), signs) if s) <= t)
    return Fraction(hits, 2 ** n)


def interval(d):
    n = len(d)
    w = sorted((d[i] + d[j]) / 2 for i in range(n) for j in range(i, n))
    big = len(w)
    k = 1
    while k < (big + 1) // 2 and untied_null_cdf(n, k) < Fraction(1, 40):
        k += 1
    return median(w), w[k - 1], w[big - k], 1 - 2 * untied_null_cdf(n, k - 1)


def two_sided_p(d):
    nz = [x for x in d if x != 0]
    if not nz:
        return Fraction(1)
    a = sorted(abs(x) for x in nz)
    def midrank(v):
        first = a.index(v) + 1
        last = len(a) - a[::-1].index(v)
        return Fraction(first + last, 2)
    ranks = [midrank(abs(x)) for x in nz]
    t = sum(r for r, x in zip(ranks, nz) if x > 0)
    up = down = 0
    for signs in product((0, 1), repeat=len(nz)):
        s = sum(r for r, g in zip(ranks, signs) if g)
        up += s >= t
        down += s <= t
    total = 2 ** len(nz)
    return min(Fraction(1), 2 * min(Fraction(up, total), Fraction(down, total)))


for d in CASES:
    est, lo, hi, cov = interval(d)
    p = two_sided_p(d)
    print(f"{d!r}: estimate {est!r}, interval [{lo!r}, {hi!r}], coverage {cov} = {float(cov)!r}, p {p} = {float(p)!r}")
