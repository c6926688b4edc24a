#!/usr/bin/env python3
"""Independent reference values of eta(theta, n) in multiple precision (mpmath), for the tests.

Not the Rust code's formulas: eta is computed from the one-dimensional form of docs/design.md section 3,
obtained from the defining integral (paper eq. (8) with the clamp of eq. (9)) by integrating the
azimuth about V analytically:

    eta(theta, n) = int_0^{pi/2} cos^n(phi) sin(phi) f(phi) dphi,
    f = 1                               for phi <= pi/2 - theta,
    f = 1 - acos(cot(phi) cot(theta))/pi  otherwise,

with 30 significant digits, split at the kink and around the peak of cos^n. For integer n the script
also evaluates the paper's eq. (16) with exact factorials in the same precision and checks that the
two agree to 1e-20, which validates the reference itself.

Output: tests/data/eta_reference.csv with header theta_deg,n,eta (eta to 20 significant digits).
Run: python3 tests/data/eta_reference.py   (needs mpmath; takes about a minute)
"""
import os
import mpmath as mp

mp.mp.dps = 30

THETAS = list(range(0, 91, 5))
NS = ["0", "0.5", "1", "1.5", "2", "2.5", "3", "4.25", "7", "10", "16.5", "31", "64", "100.7",
      "128", "200.25", "255.5", "256", "1000", "2048.5", "5000", "9999", "10000"]


def eta_phi_form(theta, n):
    if theta == 0:
        return 1 / (n + 1)
    phi0 = mp.pi / 2 - theta
    cot_t = mp.cot(theta) if theta < mp.pi / 2 else mp.mpf(0)

    def f(phi):
        if phi <= phi0:
            return mp.mpf(1)
        return 1 - mp.acos(min(mp.mpf(1), mp.cot(phi) * cot_t)) / mp.pi

    def integrand(phi):
        return mp.cos(phi) ** n * mp.sin(phi) * f(phi)

    width = 1 / mp.sqrt(n + 1)
    pts = {mp.mpf(0), mp.pi / 2, phi0}
    for k in (0.25, 0.5, 1, 2, 4, 8, 16):
        if k * width < mp.pi / 2:
            pts.add(k * width)
    pts = sorted(p for p in pts if 0 <= p <= mp.pi / 2)
    return mp.quad(integrand, pts)


def eta_closed_form(theta, n):
    n = int(n)
    s, c = mp.sin(theta), mp.cos(theta)
    if n % 2 == 0:
        m = n // 2
        total = mp.fsum(mp.mpf(4) ** r * mp.factorial(r) ** 2 / mp.factorial(2 * r + 1) * s ** (2 * r + 1)
                        for r in range(m))
        return (1 - theta / mp.pi + c / mp.pi * total) / (n + 1)
    total = mp.fsum(mp.factorial(2 * r) / (mp.mpf(4) ** r * mp.factorial(r) ** 2) * s ** (2 * r)
                    for r in range((n - 1) // 2 + 1))
    return (1 + c * total) / (2 * (n + 1))


def main():
    rows = []
    for n_text in NS:
        n = mp.mpf(n_text)
        for t_deg in THETAS:
            theta = mp.radians(t_deg)
            value = eta_phi_form(theta, n)
            if n == int(n):
                closed = eta_closed_form(theta, n)
                assert abs(value - closed) <= mp.mpf("1e-20") * closed, (t_deg, n_text, value, closed)
            rows.append(f"{t_deg},{n_text},{mp.nstr(value, 20, min_fixed=0, max_fixed=0)}")
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "eta_reference.csv")
    with open(out, "w") as fh:
        fh.write("theta_deg,n,eta\n")
        fh.write("\n".join(rows) + "\n")
    print(f"wrote {len(rows)} rows to {out}")


if __name__ == "__main__":
    main()
