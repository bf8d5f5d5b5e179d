import numpy as np
import pytest

from phonation_sweep.physics.params import ParameterError
from phonation_sweep.physics.structure import in_vacuo_modes, rayleigh_coefficients


def test_natural_frequencies_and_bandwidths_equal_targets(model):
    sp = model.params.structure
    st = model.structure
    modes = in_vacuo_modes(st.M, st.B, st.K)
    np.testing.assert_allclose(modes["natural_frequencies"], [sp.f1, sp.f2], rtol=1e-10)
    np.testing.assert_allclose(modes["bandwidths"], [sp.df1, sp.df2], rtol=1e-10)


def test_three_mass_equivalent_reproduces_mass_moment_and_inertia(model):
    mp = model.structure.mass
    l = model.params.geometry.l
    m1, m2, m3 = mp.three_masses(l)
    assert m1 + m2 + m3 == pytest.approx(mp.m)
    assert l * (m2 - m1) == pytest.approx(mp.S)
    assert l * l * (m1 + m2) == pytest.approx(mp.I)


def test_mass_is_density_times_fold_volume(model):
    from scipy.integrate import quad
    gp = model.params.geometry
    area = quad(lambda x: float(model.geometry.shape.a(x)), 0, gp.L, points=[7.1e-3])[0]
    assert model.structure.mass.m == pytest.approx(model.params.structure.rho_tissue * gp.h * area, rel=1e-10)


def test_rayleigh_coefficients_give_the_bandwidths():
    e1, e2 = rayleigh_coefficients(100, 180, 23, 29)
    for f, df in ((100, 23), (180, 29)):
        assert e1 + e2 * (2 * np.pi * f) ** 2 == pytest.approx(2 * np.pi * df)


def test_unreachable_frequencies_are_a_clear_error(preset):
    with pytest.raises(ParameterError, match="f2/f1 must be at least"):
        preset.with_overrides({"f1": 100.0, "f2": 100.5}).validate()
        from phonation_sweep.physics.model import Model
        Model.from_params(preset.with_overrides({"f1": 100.0, "f2": 100.5}))


def _numpy_moments(shape, L1, rotary):
    """m, S, I per unit rho_t h by the numpy expressions (FoldShape.a, np.sum over the 8 nodes)."""
    from phonation_sweep.physics.structure import GAUSS_8
    xg, wg = GAUSS_8
    m = S = I = 0.0
    for x_lo, x_hi, *_ in shape.pieces:
        x = 0.5 * (x_hi - x_lo) * xg + 0.5 * (x_hi + x_lo)
        w = 0.5 * (x_hi - x_lo) * wg
        a, r = shape.a(x), x - L1
        m, S, I = m + np.sum(w * a), S + np.sum(w * a * r), I + np.sum(w * a * r * r)
        if rotary:
            I += np.sum(w * a**3) / 3.0
    return m, S, I


@pytest.mark.parametrize("shape", ["c1_refit", "shifted_constant", "keep_curvature"])
def test_compiled_moments_are_the_numpy_integrals(shape):
    """structure.shape_moments (one compiled call) against the numpy expressions: bit for bit
    without rotary inertia (products, sums in numpy's pairwise order); with it to rounding (a^3 is
    libm's pow in both here, but numpy may use its own SIMD power on other machines)."""
    from phonation_sweep.physics.geometry import FoldShape
    from phonation_sweep.physics.params import GeometryParams
    from phonation_sweep.physics.structure import GAUSS_8, shape_moments
    rng = np.random.default_rng(7)
    for _ in range(100):
        gp = GeometryParams(shape=shape, L=float(rng.uniform(6e-3, 12e-3)), L1_over_L=float(rng.uniform(0.3, 0.7)),
                            shape_scale=float(rng.uniform(0.7, 1.3)))
        s = FoldShape.from_params(gp)
        assert shape_moments(s.pieces, gp.L1, *GAUSS_8, False) == _numpy_moments(s, gp.L1, False)
        np.testing.assert_allclose(shape_moments(s.pieces, gp.L1, *GAUSS_8, True), _numpy_moments(s, gp.L1, True),
                                   rtol=4e-16, atol=0)
