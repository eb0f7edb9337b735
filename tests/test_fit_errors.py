"""Bad input to the fitter: a clear ValueError naming the argument, one test each."""

import numpy as np
import pytest
from _fit_cases import measure, ngan

import brdffit


@pytest.fixture(scope="module")
def table():
    return measure(ngan("blue-acrylic"))


def test_fewer_valid_samples_than_parameters(table):
    small = table.select(np.arange(5))  # 5 samples, 8 Cook-Torrance parameters
    with pytest.raises(ValueError, match="fewer than the 8 free parameters"):
        brdffit.fit(small)


def test_samples_outside_the_fit_domain_do_not_count(table):
    _, _, to, _ = table.angles(degrees=True)
    grazing = table.select(np.nonzero(np.asarray(to) > 80.0)[0])
    with pytest.raises(ValueError, match="0 valid samples"):
        brdffit.fit(grazing)


def test_all_zero_values(table):
    with pytest.raises(ValueError, match="every value in the fit domain is zero"):
        brdffit.fit(table.with_values(np.zeros_like(np.asarray(table.values))))


def test_nan_in_values(table):
    v = np.array(table.values)
    v[7, 1] = np.nan
    with pytest.raises(ValueError, match="NaN.*sample 7"):
        brdffit.fit(table.with_values(v))


def test_single_channel_where_the_model_needs_three(table):
    one = table.with_values(np.asarray(table.values)[:, :1], channels=("y",))
    with pytest.raises(ValueError, match="1 channel.*3 values"):
        brdffit.fit(one, ngan("blue-acrylic"))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"metric": "l1"}, r"fit\(metric=...\)"),
        ({"solver": "bfgs"}, r"fit\(solver=...\)"),
        ({"fixed": ("roughness",), "init": {"m": 0.1}}, r"fit\(fixed=...\).*'roughness'"),
        ({"fixed": ("m",)}, "'m' is held at a value, but none is given"),
        ({"model": "ward"}, "unknown model 'ward'"),
        ({"init": {"alpha": 1.0}}, r"fit\(init=...\).*'alpha'"),
        ({"bounds": {"alpha": (0.0, 1.0)}}, r"fit\(bounds=...\).*'alpha'"),
        ({"bounds": {"m": (0.5, 0.2)}}, r"fit\(bounds=...\)`: 'm': bounds .* are empty"),
        ({"per_channel": ("m",)}, "'m' is shared by every channel"),
        ({"covariance": "hc3"}, "covariance"),
        ({"model_options": {"fresnel": "conductor"}}, "fresnel"),
        ({"model_options": {"colour": "red"}}, r"fit\(model_options=...\)"),
    ],
)
def test_unknown_names(table, kwargs, match):
    kwargs = dict(kwargs)
    model = kwargs.pop("model", "cook-torrance")
    with pytest.raises(ValueError, match=match):
        brdffit.fit(table, model, **kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"init": {"m": -0.1}}, r"'m': value -0.1 is outside its range > 0"),
        ({"init": {"eta": 1.0}}, r"'eta': start value 1 is outside the open range > 1"),
        ({"init": {"kd": [0.1, 0.0, 0.2]}}, r"'kd': start value \[0.1, 0, 0.2\] .* in \[0, 1\]"),
        ({"init": {"m": 1e-4}}, r"'m': start value 0.0001 .* in \[0.001, 2\]"),  # below the floor
        ({"fixed": {"m": np.nan}}, r"'m': value nan"),  # fixed too
        ({"init": {"eta": 0.5}, "multistart": 8}, r"'eta': start value 0.5"),
    ],
)
def test_initial_value_outside_its_range(table, kwargs, match):
    with pytest.raises(ValueError, match=match):
        brdffit.fit(table, **kwargs)


def test_log_metric_rejects_values_at_or_below_minus_one_over_cos(table):
    v = np.array(table.values)
    cos_i, cos_o = np.asarray(table.wi[:, 2]), np.asarray(table.wo[:, 2])
    k = int(np.argmax((cos_i > 0.5) & (cos_o > 0.5)))  # a sample inside the fit domain
    v[k, 0] = -2.0 / cos_i[k]  # f cos_i = -2
    with pytest.raises(ValueError, match="f cos theta_i > -1"):
        brdffit.fit(table.with_values(v), metric="log")


def test_small_negative_values_are_accepted(table):
    # measured tables hold small negatives around 0; every metric takes them
    v = np.array(table.values)
    v[::10] = -1e-4
    assert np.isfinite(brdffit.fit(table.with_values(v), metric="cube-root", multistart=1).cost)


def test_float64_samples_without_x64_name_both_ways_out(table):
    import jax

    assert np.asarray(table.values).dtype == np.float64
    with jax.enable_x64(False):
        with pytest.raises(ValueError, match=r"a fit of float64 samples needs JAX's x64 .*"
                                             r"dtype=numpy\.float32"):  # fmt: skip
            brdffit.fit(table)
        with pytest.raises(ValueError, match=r"`fit\(dtype=float64\)` needs"):
            brdffit.fit(table, dtype=np.float64)
