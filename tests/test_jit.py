"""`brdffit._jit.filter_jit`: array leaves traced, other leaves static (as `eqx.filter_jit`)."""

import os
import subprocess
import sys
import textwrap

import equinox as eqx
import jax
import numpy as np
import pytest

import brdffit as bf
from brdffit._jit import filter_jit


def test_arrays_are_traced_and_other_leaves_are_static():
    traces = []

    @filter_jit
    def f(x, scale, op):
        traces.append((np.shape(x), scale, op))  # runs once per compilation
        return x * scale if op == "times" else x + scale

    x = np.arange(3.0)
    np.testing.assert_array_equal(f(x, 2, "times"), [0.0, 2.0, 4.0])
    np.testing.assert_array_equal(f(x + 1.0, 2, "times"), [2.0, 4.0, 6.0])
    assert len(traces) == 1  # new values of an array: the same program
    np.testing.assert_array_equal(f(x, 3, "plus"), [3.0, 4.0, 5.0])
    assert len(traces) == 2  # a new static value: a new program
    np.testing.assert_array_equal(f(np.arange(4.0), 3, "plus"), [3.0, 4.0, 5.0, 6.0])
    assert len(traces) == 3  # a new shape


class _Scaled(eqx.Module):
    a: jax.Array
    op: str = eqx.field(static=True)

    def __call__(self, x):
        return self.a * x if self.op == "times" else self.a + x


def test_a_module_argument_keeps_its_static_fields():
    f = filter_jit(lambda m, x: m(x))
    x = np.array([1.0, 2.0])
    np.testing.assert_array_equal(f(_Scaled(np.array(3.0), "times"), x), [3.0, 6.0])
    np.testing.assert_array_equal(f(_Scaled(np.array(3.0), "plus"), x), [4.0, 5.0])


def test_a_tuple_of_outputs():
    f = filter_jit(lambda x: (x + 1.0, 2.0 * x))
    a, b = f(np.array([1.0, 2.0]))
    np.testing.assert_array_equal(a, [2.0, 3.0])
    np.testing.assert_array_equal(b, [2.0, 4.0])


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_an_eager_conductor_call_equals_its_formula(dtype):
    # the vmapped channels of a conductor, the case whose layout eqx.filter_jit's extra
    # output changed: at normal incidence and view, f = F0 D(0) G / 4 with G = 1 and
    # D(0) = 1 / (pi alpha^2), F0 = ((n - 1)^2 + k^2) / ((n + 1)^2 + k^2)
    n, k, alpha = np.array([0.18, 0.42, 1.37]), np.array([3.42, 2.35, 1.77]), 0.2
    model = bf.GGXConductor(alpha, n, k)
    z = np.array([[0.0, 0.0, 1.0]], dtype)
    f = np.asarray(model(z, z))
    f0 = ((n - 1) ** 2 + k**2) / ((n + 1) ** 2 + k**2)
    want = f0 / (np.pi * alpha**2) / 4.0
    rtol = 1e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(f[0], want, rtol=rtol)


def test_a_dict_of_arrays_and_static_leaves():
    f = filter_jit(lambda d, n: d["a"] * n + d["b"])
    out = f({"a": np.array([1.0, 2.0]), "b": np.array(0.5)}, 3)
    np.testing.assert_array_equal(out, [3.5, 6.5])


def test_an_eager_call_on_pairs_sharded_over_two_devices_runs_sharded(tmp_path):
    # the docs' recipe for using every core (docs/models.md): in a process with two host
    # devices, model(wi, wo) on sharded directions returns the unsharded values, sharded
    script = textwrap.dedent(
        """
        import sys
        import jax
        import numpy as np
        from jax.sharding import NamedSharding, PartitionSpec as P
        import brdffit as bf
        rng = np.random.default_rng(0)
        v = rng.normal(size=(2, 4096, 3))
        v[..., 2] = np.abs(v[..., 2])
        wi, wo = (x / np.linalg.norm(x, axis=-1, keepdims=True) for x in v.astype(np.float32))
        model = bf.GGXConductor(0.2, np.array([0.18, 0.42, 1.37]), np.array([3.42, 2.35, 1.77]))
        pairs = NamedSharding(jax.make_mesh((jax.device_count(),), ("pairs",)), P("pairs"))
        f = model(jax.device_put(wi, pairs), jax.device_put(wo, pairs))
        np.save(sys.argv[1], np.stack([np.asarray(f), np.asarray(model(wi, wo))]))
        print(jax.device_count(), len(f.sharding.device_set))
        """
    )
    out = tmp_path / "f.npy"
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    run = subprocess.run(
        [sys.executable, "-c", script, str(out)], capture_output=True, text=True, env=env,
        check=True,
    )
    assert run.stdout.split() == ["2", "2"]  # two devices, and the result on both
    sharded, whole = np.load(out)
    assert np.all(np.isfinite(whole)) and np.max(whole) > 0
    np.testing.assert_allclose(sharded, whole, rtol=1e-6, atol=0)
