"""The exact zero-order-hold discretisation of the paper's two command filters at 1 kHz, tabulated.

Values are those scipy.linalg.expm gives for ThirdOrderFilter (section VII.a: altitude 0.125/(s+0.5)^3,
speed 1/(s+1)^3, dt 1 ms) on the host they were made on (tests/fcs/law/test_control_blocks.py recomputes
them with scipy: within 4 ulp, as scipy's own rounding follows the CPU's BLAS kernels). The table, not
scipy, is what the law flies: the same bits on every machine. A process that flies the paper's filters so never imports scipy (about
0.1-0.3 s of a warm restart); any other gain, pole or step is computed with scipy at construction.
"""
from __future__ import annotations

# (gain, pole [rad/s], dt [s]) -> (Phi 3x3, Gamma 3)
ZOH = {
    (0.125, 0.5, 0.001): (
        ((0.9999999999791744, 0.0009999998750416588, 4.997500624895847e-07),
         (-6.246875781119809e-08, 0.9999996251666277, 0.0009992502499479245),
         (-0.0001249062812434906, -0.0007495001562187547, 0.9985007497917058)),
        (2.0825522395616344e-11, 6.246875781119809e-08, 0.0001249062812434906)),
    (1.0, 1.0, 0.001): (
        ((0.9999999998334583, 0.0009999995003332084, 4.995002499166874e-07),
         (-4.995002499166874e-07, 0.9999985013327085, 0.0009985009995834581),
         (-0.0009985009995834584, -0.002996002499000292, 0.9970029983339581)),
        (1.6654171665278086e-10, 4.995002499166874e-07, 0.0009985009995834584)),
}
