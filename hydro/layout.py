"""Index layout of the packed hydrodynamic parameter vector ``c``.

One float64 array, so that the same force functions run as plain Python, as
numba-compiled code inside MuJoCo's passive-force hook, and inside the scipy
reference solver.  Units: see ``NAMES``.
"""

#: (name, unit) in vector order. Primed coefficients are dimensionless.
NAMES = (
    ("rho", "kg/m^3"),  # water density
    ("L", "m"),  # reference length
    ("S", "m^2"),  # reference area
    ("D", "m"),  # propeller diameter
    ("l_b", "m"),  # bladder position along body x
    ("X0", "-"),
    ("Xn", "-"),
    ("Kp", "-"),
    ("Kn", "-"),
    ("Ya", "-"),
    ("Yr", "-"),
    ("Ydh", "-"),
    ("Zb", "-"),
    ("Zp", "-"),
    ("Zq", "-"),
    ("Zdv", "-"),
    ("Kb", "-"),
    ("Kq", "-"),
    ("Kdv", "-"),
    ("Mb", "-"),
    ("Mp", "-"),
    ("Mq", "-"),
    ("Mdv", "-"),
    ("Na", "-"),
    ("Nr", "-"),
    ("Ndh", "-"),
)

(RHO, L, S, D, LB, X0, XN, KP, KN, YA, YR, YDH, ZB, ZP, ZQ, ZDV, KB, KQ, KDV, MB, MP, MQ,
 MDV, NA, NR, NDH) = range(len(NAMES))
SIZE = len(NAMES)
INDEX = {name: i for i, (name, _unit) in enumerate(NAMES)}
