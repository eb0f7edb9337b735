"""Parameter declarations (brdffit._parameters): constraints, transforms, model checks."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import assert_allclose

import brdffit as bf
from brdffit import Above, Interval, IorFromF0, NonNegative, Positive

CONSTRAINTS = [
    (NonNegative(), [1e-3, 0.5, 40.0], 0.0, np.inf),
    (Positive(), [1e-3, 0.5, 40.0], 0.0, np.inf),
    (Above(1.0), [1.001, 1.5, 4000.0], 1.0, np.inf),
    (Interval(0.0, 1.0), [1e-3, 0.5, 0.999], 0.0, 1.0),
    (Interval(1e-3, 2.0), [2e-3, 0.5, 1.999], 1e-3, 2.0),
    # eta_from_f0(1e-4) = 1.0202, eta_from_f0(0.995) = 798.0
    (IorFromF0(1e-4, 0.995), [1.03, 1.5, 100.0], 1.0202, 798.0),
]
IDS = ["nonneg", "positive", "above", "unit", "interval", "ior"]


@pytest.mark.parametrize("c, x, lo, hi", CONSTRAINTS, ids=IDS)
def test_transform_round_trip_and_range(c, x, lo, hi):
    u = c.to_unconstrained(np.asarray(x))
    assert_allclose(c.to_physical(u), x, rtol=1e-12)
    wide = np.asarray(c.to_physical(jnp.linspace(-30.0, 30.0, 61)))
    # the map itself keeps the value in range: nothing is clipped
    assert np.all(wide >= lo * (1 - 1e-4)) and np.all(wide <= hi * (1 + 1e-4))
    # its derivative is finite far beyond the ends too (no 0 * inf; exp itself overflows
    # past u = 709 in float64)
    grad = jax.vmap(jax.grad(lambda v: c.to_physical(v)))(jnp.linspace(-700.0, 700.0, 15))
    assert np.all(np.isfinite(np.asarray(grad)))


def test_transforms_against_hand_values():
    assert_allclose(NonNegative().to_unconstrained(np.array(0.25)), np.log(0.25), rtol=1e-15)
    assert_allclose(Above(1.0).to_unconstrained(np.array(1.5)), np.log(0.5), rtol=1e-15)
    # sigmoid: lo + (hi - lo) / (1 + exp(-u)); u = log(t / (1 - t)) with t = 0.25
    assert_allclose(Interval(0.0, 1.0).to_unconstrained(np.array(0.2)), np.log(0.25), rtol=1e-14)
    assert_allclose(Interval(2.0, 4.0).to_physical(np.log(3.0)), 2.0 + 2.0 * 0.75, rtol=1e-15)
    # eta from F0: eta = 1.5 has F0 = 0.04; F0 = 0.04 is t = (0.04 - lo)/(hi - lo)
    c = IorFromF0(0.0, 1.0)
    assert_allclose(c.to_unconstrained(np.array(1.5)), np.log(0.04 / 0.96), rtol=1e-13)
    assert_allclose(c.to_physical(np.log(0.25 / 0.75)), 3.0, rtol=1e-13)  # sqrt F0 = 0.5


@pytest.mark.parametrize(
    "c, x", [(NonNegative(), 0.0), (Interval(0, 1), 1.0), (Interval(0, 1), 0.0)]
)
def test_contains_is_the_open_range(c, x):
    assert not c.contains(np.array(x))
    assert c.admits(np.array(x))  # a model may be built at the end of the range


def test_open_constraints_admit_only_their_inside():
    assert not Above(1.0).admits(np.array(1.0)) and not Positive().admits(np.array(0.0))


def test_bounds_narrow_a_constraint():
    assert NonNegative().bounded(None, 2.0) == Interval(0.0, 2.0)
    assert Interval(0.0, 1.0).bounded(0.2, None) == Interval(0.2, 1.0)
    assert NonNegative().bounded(0.5, None) == Above(0.5)
    narrowed = IorFromF0(1e-4, 0.995).bounded(1.2, 3.0)
    assert_allclose([narrowed.lo, narrowed.hi], [1.2, 3.0], rtol=1e-12)
    with pytest.raises(ValueError, match="are empty"):
        Interval(0.0, 1.0).bounded(2.0, 3.0)


def test_models_declare_their_parameters_once():
    ct = bf.CookTorrance.declared()
    assert [p.name for p in ct] == ["kd", "ks", "m", "eta"]
    by = {p.name: p for p in ct}
    assert by["kd"].per_channel and by["kd"].linear and by["ks"].linear
    assert not by["m"].per_channel and not by["m"].linear and by["m"].grid
    assert by["eta"].may_be_per_channel and not by["m"].may_be_per_channel
    assert bf.CookTorrance.channels_independent
    # the defaults build the model with no arguments, inside the fit's ranges
    model = bf.CookTorrance()
    for p in ct:
        assert p.constraint.contains(np.asarray(model.get(p.name)))


def test_model_construction_checks_the_domain_and_shape():
    with pytest.raises(ValueError, match=r"CookTorrance\(m\)` must be > 0"):
        bf.CookTorrance(m=0.0)
    with pytest.raises(ValueError, match="shared by the channels"):
        bf.CookTorrance(m=np.array([0.1, 0.2, 0.3]))
    with pytest.raises(ValueError, match=r"Lambert\(kd\)` must be >= 0"):
        bf.Lambert(kd=-0.1)
    with pytest.raises(ValueError, match="scalar or a per-channel vector"):
        bf.Lambert(kd=np.ones((2, 2)))
    # a value outside the fit's range but inside the domain builds (m below the floor)
    assert float(bf.CookTorrance(m=1e-4).m) == 1e-4


def test_model_round_trips_through_its_dict():
    model = bf.CookTorrance(np.array([0.1, 0.2, 0.3]), 0.5, 0.07, 1.7, fresnel="schlick")
    d = model.to_dict()
    assert d == {
        "model": "cook-torrance",
        "params": {"kd": [0.1, 0.2, 0.3], "ks": 0.5, "m": 0.07, "eta": 1.7},
        "options": {"distribution": "beckmann", "fresnel": "schlick"},
    }
    back = bf.model_from_dict(d)
    assert type(back) is bf.CookTorrance and back.fresnel == "schlick"
    assert_allclose(back.kd, [0.1, 0.2, 0.3])


def test_the_registry_names_every_built_in_model():
    names = bf.model_names()
    for n in ("lambert", "phong", "blinn-phong", "cook-torrance", "coupled-cook-torrance"):
        assert n in names and bf.model_class(n).name == n
    with pytest.raises(ValueError, match="unknown model 'cook-torrence'.*cook-torrance"):
        bf.model_class("cook-torrence")
