"""The stand-in arm of the interop drivers (fake_driver.py on Cyclone DDS, rclpy_peer.py on ROS 2
rclpy): two decoupled geared DC motors driving constant inertias, no DDS here.

Model, per joint i (DESIGN.md plant values, q = r*theta_m, gravity and coupling left out):
    J_i q'' = (K_m / r) I - b q',     L I' = v - R I - (K_b / r) q'
    J_i = D_ii(q = [0, pi/2]) + J_m / r^2,   b = B_m / r^2
integrated with the exact zero-order-hold discretisation of a fixed step.
"""

import math

# ----------------------------------------------------------------------------- the model

# DESIGN.md "Plant parameters" (paper Tables 1 and 2; R, L, K_m from the note there).
LINK_MASS = (15.0, 6.0)
LINK_LENGTH = (1.0, 1.0)
LINK_COM = (0.5, 0.5)
LINK_INERTIA = (5.0, 2.0)
K_B = (0.26, 0.26)
K_M = (0.26, 0.26)
J_M = (0.0002, 0.0002)
B_M = (0.000817, 0.00138)
GEAR = (1 / 107.82, 1 / 53.7063)
R_OHM = (1.6, 1.6)
L_H = (0.001, 0.001)
Q_LINEARISED = (0.0, math.pi / 2)


def diagonal_inertia(q2: float) -> tuple:
    """D_11, D_22 of the two-link arm's inertia matrix at elbow angle q2."""
    m1, m2 = LINK_MASS
    l1, _ = LINK_LENGTH
    c1, c2 = LINK_COM
    i1, i2 = LINK_INERTIA
    d11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * math.cos(q2)) + i1 + i2
    d22 = m2 * c2**2 + i2
    return d11, d22


def _matmul(a, b):
    n, m, p = len(a), len(b), len(b[0])
    return [[sum(a[i][k] * b[k][j] for k in range(m)) for j in range(p)] for i in range(n)]


def expm(a):
    """Matrix exponential (scaling and squaring + Taylor series); small dense matrices."""
    n = len(a)
    norm = max(sum(abs(x) for x in row) for row in a)
    s = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    scaled = [[x / 2**s for x in row] for row in a]
    result = [[float(i == j) for j in range(n)] for i in range(n)]
    term = [row[:] for row in result]
    for k in range(1, 30):
        term = [[x / k for x in row] for row in _matmul(term, scaled)]
        result = [[result[i][j] + term[i][j] for j in range(n)] for i in range(n)]
    for _ in range(s):
        result = _matmul(result, result)
    return result


class Joint:
    """One motor + gear + inertia; state x = [q, q', I]; exact ZOH step of length h."""

    def __init__(self, i: int, h: float, q0: float):
        r = GEAR[i]
        self.j_eff = diagonal_inertia(Q_LINEARISED[1])[i] + J_M[i] / r**2
        b = B_M[i] / r**2
        a = [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, -b / self.j_eff, K_M[i] / (r * self.j_eff), 0.0],
            [0.0, -K_B[i] / (r * L_H[i]), -R_OHM[i] / L_H[i], 1.0 / L_H[i]],
            [0.0, 0.0, 0.0, 0.0],
        ]
        e = expm([[x * h for x in row] for row in a])
        self.ad = [row[:3] for row in e[:3]]
        self.bd = [row[3] for row in e[:3]]
        self.x = [q0, 0.0, 0.0]

    def step(self, v: float, n: int) -> None:
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = self.ad
        b0, b1, b2 = self.bd
        q, w, i = self.x
        for _ in range(n):
            q, w, i = (
                a00 * q + a01 * w + a02 * i + b0 * v,
                a10 * q + a11 * w + a12 * i + b1 * v,
                a20 * q + a21 * w + a22 * i + b2 * v,
            )
        self.x = [q, w, i]


class Plant:
    """The two joints, advanced on a fixed step grid anchored at t0 (monotonic seconds)."""

    def __init__(self, h: float, q0, t0: float):
        self.h = h
        self.t0 = t0
        self.k = 0  # steps done
        self.joints = [Joint(i, h, q0[i]) for i in range(2)]

    def advance_to(self, t: float, v) -> None:
        target = int(round((t - self.t0) / self.h))
        n = target - self.k
        if n > 0:
            for j, vi in zip(self.joints, v):
                j.step(vi, n)
            self.k = target

    @property
    def time(self) -> float:
        return self.t0 + self.k * self.h

    def q(self):
        return [j.x[0] for j in self.joints]

    def dq(self):
        return [j.x[1] for j in self.joints]
