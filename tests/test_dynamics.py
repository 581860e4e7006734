"""The analytic models, term by term: re-derived symbolically (lagrange), as published (paper), energy,
equilibria and signs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.analytic import AnalyticPlant
from unicycle_xval.core.params import DEFAULT, Params

P = DEFAULT.plant
RNG_STATES = np.random.default_rng(20101).uniform([-10, -math.pi, -20, -20], [10, math.pi, 20, 20], (200, 4))


def _lagrange_by_sympy():
    """M, C, G from the kinetic and potential energy of wheel and frame, by Euler-Lagrange (sympy)."""
    t = sp.symbols("t")
    rw, rf, mw, mf, If, Iw, g = sp.symbols("rw rf mw mf If Iw g", positive=True)
    th, ph = sp.Function("theta")(t), sp.Function("phi")(t)
    q = [th, ph]
    wheel = sp.Matrix([rw * th, rw])  # axle: rolls, x = rw theta
    frame = sp.Matrix([rw * th + rf * sp.sin(ph), rw + rf * sp.cos(ph)])  # frame centre of mass
    vw, vf = wheel.diff(t), frame.diff(t)
    T = (mw * vw.dot(vw) + Iw * th.diff(t) ** 2 + mf * vf.dot(vf) + If * ph.diff(t) ** 2) / 2
    V = mw * g * wheel[1] + mf * g * frame[1]
    L = T - V
    eqs = [sp.expand(sp.diff(L.diff(qi.diff(t)), t) - L.diff(qi)) for qi in q]
    qdd = [qi.diff(t, 2) for qi in q]
    M = sp.Matrix(2, 2, lambda i, j: eqs[i].coeff(qdd[j]))
    rest = [sp.simplify(eqs[i] - sum(M[i, j] * qdd[j] for j in range(2))) for i in range(2)]
    G = [sp.simplify(V.diff(qi)) for qi in q]
    C = [sp.simplify(rest[i] - G[i]) for i in range(2)]
    x = sp.symbols("theta phi theta_dot phi_dot")
    subs = {th.diff(t): x[2], ph.diff(t): x[3]}
    subs_pos = {th: x[0], ph: x[1]}
    consts = (rw, rf, mw, mf, If, Iw, g)

    def fn(expr):
        e = sp.sympify(expr).subs(subs).subs(subs_pos)
        return sp.lambdify((x, consts), e, "math")

    return (lambda s, c: np.array([[fn(M[i, j])(s, c) for j in range(2)] for i in range(2)]),
            lambda s, c: np.array([fn(Ci)(s, c) for Ci in C]),
            lambda s, c: np.array([fn(Gi)(s, c) for Gi in G]))


@pytest.fixture(scope="module")
def sympy_terms():
    return _lagrange_by_sympy()


@pytest.mark.parametrize("plant", [P, Params().replace(plant={"mf": 85.0, "rf": 0.41, "Iw": 0.2}).plant],
                         ids=["table1", "other"])
def test_lagrange_matches_symbolic_derivation(sympy_terms, plant):
    M_s, C_s, G_s = sympy_terms
    model = AnalyticModel(plant, "lagrange")
    consts = (plant.rw, plant.rf, plant.mw, plant.mf, plant.If, plant.Iw, plant.g)
    for s in RNG_STATES:
        q, qd = s[:2], s[2:]
        np.testing.assert_allclose(model.mass_matrix(q), M_s(s, consts), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(model.bias(q, qd), C_s(s, consts), rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(model.gravity(q), G_s(s, consts), rtol=1e-12, atol=1e-12)


def test_paper_model_is_section_3_2_term_by_term():
    model = AnalyticModel(P, "paper")
    rw, rf, mw, mf, If, Iw, g = P.rw, P.rf, P.mw, P.mf, P.If, P.Iw, P.g
    for th, ph, thd, phd in RNG_STATES:
        c, s = math.cos(ph), math.sin(ph)
        M = [[Iw + rw**2 * (mf + mw), mf * rw * rf * c], [mf * rw * rf * c, If + rf**2 * c**2 * mf]]
        C = [-mf * rf * rw * phd**2 * s, -mf * rf**2 * phd**2 * s * c]
        G = [0.0, -mf * rf * g * s]
        np.testing.assert_allclose(model.mass_matrix([th, ph]), M, rtol=1e-15)
        np.testing.assert_allclose(model.bias([th, ph], [thd, phd]), C, rtol=1e-15, atol=1e-13)
        np.testing.assert_allclose(model.gravity([th, ph]), G, rtol=1e-15, atol=1e-13)
        np.testing.assert_allclose(model.friction([thd, phd]), [P.mu_theta * thd, P.mu_phi * phd], rtol=1e-15)


def test_models_differ_only_by_the_vertical_frame_velocity():
    paper, lagrange = AnalyticModel(P, "paper"), AnalyticModel(P, "lagrange")
    for s in RNG_STATES:
        dM = lagrange.mass_matrix(s[:2]) - paper.mass_matrix(s[:2])
        np.testing.assert_allclose(dM, [[0, 0], [0, P.mf * P.rf**2 * math.sin(s[1]) ** 2]], atol=1e-13)
        dC = lagrange.bias(s[:2], s[2:]) - paper.bias(s[:2], s[2:])
        np.testing.assert_allclose(dC, [0, P.mf * P.rf**2 * s[3] ** 2 * math.sin(s[1]) * math.cos(s[1])],
                                   atol=1e-11)


def test_generalised_force_semantics():
    np.testing.assert_array_equal(AnalyticModel.generalized_force(2.5, "paper"), [0.0, 2.5])
    np.testing.assert_array_equal(AnalyticModel.generalized_force(2.5, "motor"), [-2.5, 2.5])
    with pytest.raises(ValueError, match="actuation"):
        AnalyticModel.generalized_force(1.0, "wheel")


def test_accelerations_solve_the_equations_of_motion():
    for kind in ("paper", "lagrange"):
        model = AnalyticModel(P, kind)
        for s in RNG_STATES[:50]:
            for actuation in ("paper", "motor"):
                qdd = model.accelerations(s[:2], s[2:], 7.0, actuation=actuation)
                lhs = model.mass_matrix(s[:2]) @ qdd + model.bias(s[:2], s[2:]) + model.gravity(s[:2]) \
                    + model.friction(s[2:])
                np.testing.assert_allclose(lhs, model.generalized_force(7.0, actuation), atol=1e-9)
            # clamped: the wheel does not move, and the phi row holds with theta_ddot = 0
            qdd = model.accelerations(s[:2], [0.0, s[3]], 7.0, clamped=True)
            assert qdd[0] == 0.0
            M = model.mass_matrix(s[:2])
            row = M[1, 1] * qdd[1] + model.bias(s[:2], [0, s[3]])[1] + model.gravity(s[:2])[1] \
                + P.mu_phi * s[3]
            assert row == pytest.approx(7.0, abs=1e-9)


@pytest.mark.parametrize("kind", ["paper", "lagrange"])
@pytest.mark.parametrize("clamped", [False, True], ids=["free", "clamped"])
def test_each_model_conserves_its_own_energy(kind, clamped):
    frictionless = Params().replace(plant={"mu_phi": 0.0, "mu_theta": 0.0})
    plant = AnalyticPlant(frictionless, kind=kind)
    plant.reset(np.array([0.0, math.radians(30), 0.0, 0.0]), clamped=clamped, actuation="paper")
    e0 = plant.model.energy(plant.observe().state)
    drift = 0.0
    for _ in range(5000):  # 5 s, through the fall and several swings
        plant.advance(0.0)
        drift = max(drift, abs(plant.model.energy(plant.observe().state) - e0))
    # energy scale: mf g rf = 44 J; the frame swings through 180 deg, so the kinetic energy is of that order
    assert drift / (P.mf * P.g * P.rf) < 1e-9, f"relative energy drift {drift / (P.mf * P.g * P.rf):.2e}"


def _jacobian(model, state, clamped=False):
    eps = 1e-6
    J = np.empty((4, 4))
    for j in range(4):
        d = np.zeros(4)
        d[j] = eps
        J[:, j] = (model.derivative(state + d, clamped=clamped) - model.derivative(state - d, clamped=clamped)) / (2 * eps)
    return J


@pytest.mark.parametrize("kind", ["paper", "lagrange"])
def test_upright_unstable_hanging_stable_with_closed_form_eigenvalues(kind):
    model = AnalyticModel(P, kind)
    m11, a, j, k = P.Iw + P.rw**2 * (P.mf + P.mw), P.mf * P.rw * P.rf, P.If + P.mf * P.rf**2, P.mf * P.rf * P.g
    # At phi = 0 and phi = pi both models have M22 = If + mf rf^2 and M12 = +-a. The linearised equations
    # det(M s^2 + D s + K) = 0 factor as s * (det M s^3 + (m11 mu_phi + mu_theta M22) s^2 + (m11 K22 +
    # mu_theta mu_phi) s + mu_theta K22) with K22 = -k upright and +k hanging down.
    for phi, k22 in ((0.0, -k), (math.pi, k)):
        cubic = [m11 * j - a * a, m11 * P.mu_phi + P.mu_theta * j, m11 * k22 + P.mu_theta * P.mu_phi,
                 P.mu_theta * k22]
        expected = np.sort_complex(np.append(np.roots(cubic), 0.0))
        got = np.sort_complex(np.linalg.eigvals(_jacobian(model, np.array([0.0, phi, 0.0, 0.0]))))
        np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6)
        if phi == 0.0:
            assert got.real.max() > 1.0  # a real unstable pole: upright falls
        else:
            assert np.sort(got.real)[-1] == pytest.approx(0.0, abs=1e-6)  # theta itself is free
            assert np.sort(got.real)[-2] < 0  # the swing decays
    # Clamped rig: J s^2 + mu_phi s -+ k = 0 in closed form.
    for phi, sign in ((0.0, -1), (math.pi, 1)):
        disc = complex(P.mu_phi**2 - 4 * j * sign * k)
        expected = np.sort_complex(np.array([(-P.mu_phi + disc**0.5) / (2 * j), (-P.mu_phi - disc**0.5) / (2 * j)]))
        J = _jacobian(model, np.array([0.0, phi, 0.0, 0.0]), clamped=True)
        got = np.sort_complex(np.linalg.eigvals(J[np.ix_([1, 3], [1, 3])]))
        np.testing.assert_allclose(got, expected, rtol=1e-6)


@pytest.mark.parametrize("kind", ["paper", "lagrange"])
@pytest.mark.parametrize("actuation", ["paper", "motor"])
def test_positive_frame_torque_gives_positive_phi_acceleration(kind, actuation):
    model = AnalyticModel(P, kind)
    for phi in np.radians([-60, -30, 0, 30, 60]):
        q, qd = np.array([0.0, phi]), np.zeros(2)
        gain = model.accelerations(q, qd, 1.0, actuation=actuation) - model.accelerations(q, qd, 0.0, actuation=actuation)
        assert gain[1] > 0
        clamped_gain = model.accelerations(q, qd, 1.0, clamped=True)[1] - model.accelerations(q, qd, 0.0, clamped=True)[1]
        assert clamped_gain > 0


def test_positive_phi_tilts_frame_towards_plus_x_and_gravity_pulls_it_further():
    model = AnalyticModel(P, "lagrange")
    # the frame falls the way it leans: phi_ddot > 0 at small positive phi, clamped and free
    assert model.accelerations([0, 0.1], [0, 0], clamped=True)[1] > 0
    assert model.accelerations([0, 0.1], [0, 0])[1] > 0
    # and, free, the wheel rolls backwards (-x) as the frame falls forwards
    assert model.accelerations([0, 0.1], [0, 0])[0] < 0


def test_unknown_model_kind_is_rejected():
    with pytest.raises(ValueError, match="model kind"):
        AnalyticModel(P, "newton")


def test_derivative_is_the_rates_then_the_accelerations_with_its_defaults():
    """derivative(state) = (theta_dot, phi_dot, theta_ddot, phi_ddot) with no torque, paper actuation, wheel free
    (the defaults a solver calls it with); the clamped rig's theta_ddot is 0."""
    model = AnalyticModel(P, "lagrange")
    rng = np.random.default_rng(11)
    for _ in range(20):
        state = rng.uniform(-2.0, 2.0, 4)
        d = model.derivative(state)
        np.testing.assert_array_equal(d[:2], state[2:])
        np.testing.assert_array_equal(d[2:], model.accelerations(state[:2], state[2:], 0.0, actuation="paper",
                                                                 clamped=False))
        assert model.derivative(state, 5.0, clamped=True)[2] == 0.0
        assert not np.array_equal(model.derivative(state, 5.0, actuation="motor"),
                                  model.derivative(state, 5.0, actuation="paper"))


def test_a_model_pickles_and_its_copy_computes_the_same_accelerations():
    """A model may be sent to a worker process: its inner-loop closure is remade on the other side."""
    import pickle

    for kind in ("paper", "lagrange"):
        model = AnalyticModel(DEFAULT.plant, kind)
        copy = pickle.loads(pickle.dumps(model))
        for args in ((0.3, 0.1, -0.2, 1.5, True, False), (-1.0, 2.0, 0.5, -3.0, False, True)):
            assert copy._acc(*args) == model._acc(*args) == AnalyticModel._acc(model, *args)
