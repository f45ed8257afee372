"""Fixed-step RK4 of the plant against scipy's solve_ivp at tight tolerances."""
import numpy as np
from scipy.integrate import solve_ivp

from sim_bridge.plant.integrator import PlantIntegrator
from sim_bridge.plant.model import coeffs, rhs
from sim_bridge.plant.params import PRESETS
from sim_bridge.plant.trim import trim


def test_rk4_agrees_with_solve_ivp_open_loop():
    p = PRESETS["paper-corner"]
    t = trim(PRESETS["nominal"])  # start the uncertain plant off its own trim: it moves
    x0 = t.state()
    x0[3] += np.radians(0.5)
    u = (t.beta + 0.05, t.elevator_rad + 0.002)
    integ = PlantIntegrator(p, x0)
    n = 5000
    for _ in range(n):
        integ.step(u[0], u[1], 0.001)
    c = coeffs(p)
    sol = solve_ivp(lambda _t, x: rhs(*x, u[0], u[1], c), (0.0, n * 0.001), x0,
                    method="DOP853", rtol=1e-12, atol=1e-12)
    ref = sol.y[:, -1]
    got = integ.state()
    scale = np.array([1.0, 1.0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3])
    assert np.all(np.abs(got - ref) < 1e-6 * np.maximum(np.abs(ref), 1.0) + 1e-9 * scale), (got - ref)


def test_rk4_substeps_converge_at_fourth_order():
    p = PRESETS["nominal"]
    x0 = trim(p).state()
    x0[3] += np.radians(1.0)

    def final(substeps):
        integ = PlantIntegrator(p, x0, substeps)
        for _ in range(200):
            integ.step(0.2, -0.006, 0.01)
        return integ.state()

    e1 = np.abs(final(1) - final(8))[3]
    e2 = np.abs(final(2) - final(8))[3]
    assert e1 / e2 > 10  # 2^4 = 16 for a fourth-order method


def test_integrator_step_creates_no_numpy_arrays():
    integ = PlantIntegrator(PRESETS["nominal"], trim(PRESETS["nominal"]).state())
    before = integ.x
    integ.step(0.17, -0.007, 0.001)
    assert integ.x is before and all(isinstance(v, float) for v in integ.x)
