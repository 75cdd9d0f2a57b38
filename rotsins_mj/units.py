"""Engineering units <-> SI, in one place.

Everything inside the package is SI (rad, rad/s, m, m/s, m/s^2, s). Engineering units appear only
at the edges (scenario files, reports, plots) and are converted with the constants below:
multiply an engineering value by the constant to get SI, divide an SI value to get engineering.
"""

import math

DEG = math.pi / 180.0                 #: degree -> rad
ARCMIN = DEG / 60.0                   #: arc minute -> rad
ARCSEC = DEG / 3600.0                 #: arc second -> rad
HOUR = 3600.0                         #: hour -> s
DEG_PER_H = DEG / HOUR                #: deg/h -> rad/s
DEG_PER_SQRT_H = DEG / math.sqrt(HOUR)  #: deg/sqrt(h) -> rad/sqrt(s)
G0 = 9.80665                          #: standard gravity, for "g" and "micro-g" specs only
MICRO_G = 1e-6 * G0                   #: micro-g -> m/s^2
MGAL = 1e-5                           #: milligal (a gravity anomaly; KF-GINS's accelerometer bias unit) -> m/s^2
PPM = 1e-6                            #: parts per million -> 1
NMI = 1852.0                          #: nautical mile -> m
KM = 1e3                              #: km (a correlation distance) -> m
KNOT = NMI / HOUR                     #: knot (nautical mile per hour) -> m/s
DEG_PER_H_PER_SQRT_H = DEG_PER_H / math.sqrt(HOUR)  #: deg/h/sqrt(h) (rate random walk) -> rad/s/sqrt(s)
MICRO_G_PER_SQRT_HZ = MICRO_G         #: micro-g/sqrt(Hz) (velocity random walk) -> m/s/sqrt(s)
MICRO_G_PER_SQRT_H = MICRO_G / math.sqrt(HOUR)  #: micro-g/sqrt(h) (acceleration random walk) -> m/s^2/sqrt(s)
MM_PER_S = 1e-3                       #: mm/s (velocity quantum) -> m/s
MM = 1e-3                             #: mm (lever arm) -> m
MS = 1e-3                             #: ms (time skew) -> s
MICRO_G_PER_G2 = MICRO_G / G0**2      #: micro-g/g^2 (accelerometer quadratic term) -> s^2/m
