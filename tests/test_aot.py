"""brdffit._aot: executables on disk match plain jit, hit across processes, never go stale."""

import os
import shutil
import subprocess
import sys
import textwrap
import threading

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import brdffit as bf
from brdffit import _aot


class Lobe(eqx.Module):
    """A small model-like pytree: array leaves and a static field."""

    a: jax.Array
    b: jax.Array
    kind: str = eqx.field(static=True, default="exp")


def make_fn():
    """A fresh function object each call, the same code: what a new process sees."""

    @eqx.filter_jit
    def fn(lobe, x, n):
        a, b = lobe.a.astype(x.dtype), lobe.b.astype(x.dtype)  # in x's dtype (strict promotion)
        y = a * jnp.exp(-b * x) if lobe.kind == "exp" else a / (1 + b * x)
        return {"sum": jnp.sum(y) * n, "y": y}

    return fn


def args(size=5, kind="exp", n=3):
    lobe = Lobe(jnp.asarray(2.0), jnp.asarray([[0.5, 1.5]]), kind)  # (1, 2) against x (n, 1)
    x = np.linspace(0.0, 1.0, size)[:, None]
    return lobe, x, n


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BRDFFIT_CACHE_DIR", str(tmp_path))
    _aot.forget()
    _aot.STATS.clear()
    yield tmp_path / "aot"
    _aot.forget()


def files(folder):
    return sorted(os.listdir(folder)) if folder.exists() else []


def assert_same(out, ref):
    for leaf, want in zip(jax.tree.leaves(out), jax.tree.leaves(ref), strict=True):
        assert not np.any(np.isnan(leaf))
        np.testing.assert_array_equal(leaf, want)


def test_same_results_as_plain_jit(cache):
    fn = make_fn()
    ref = fn(*args())
    out = _aot.cached_call("test.lobe", ("v1",), fn, *args())
    assert _aot.STATS == {"miss": 1}
    assert_same(out, ref)
    assert out["y"].dtype == ref["y"].dtype == jnp.float64
    again = _aot.cached_call("test.lobe", ("v1",), fn, *args())
    assert _aot.STATS == {"miss": 1, "memo": 1}
    assert_same(again, ref)
    assert len(files(cache)) == 1


def test_a_fresh_process_loads_from_disk(cache):
    ref = make_fn()(*args())
    _aot.cached_call("test.lobe", ("v1",), make_fn(), *args())
    _aot.forget()  # what a new process has: the files, nothing in memory
    out = _aot.cached_call("test.lobe", ("v1",), make_fn(), *args())
    assert _aot.STATS == {"miss": 1, "hit": 1}
    assert_same(out, ref)


@pytest.mark.parametrize(
    "change",
    [
        {"key": ("v2",)},
        {"name": "test.other"},
        {"size": 6},  # another shape
        {"kind": "rational"},  # a static field of a node
        {"n": 4},  # a static leaf
    ],
)
def test_a_changed_key_misses(cache, change):
    name, key = change.pop("name", "test.lobe"), change.pop("key", ("v1",))
    _aot.cached_call("test.lobe", ("v1",), make_fn(), *args())
    _aot.forget()
    ref = make_fn()(*args(**change))
    out = _aot.cached_call(name, key, make_fn(), *args(**change))
    assert _aot.STATS == {"miss": 2}
    assert_same(out, ref)
    assert len(files(cache)) == 2


def test_another_dtype_misses(cache):
    lobe, x, n = args()
    _aot.cached_call("test.lobe", (), make_fn(), lobe, x, n)
    _aot.forget()
    out = _aot.cached_call("test.lobe", (), make_fn(), lobe, x.astype(np.float32), n)
    assert _aot.STATS == {"miss": 2}
    assert_same(out, make_fn()(lobe, x.astype(np.float32), n))


def test_cached_compile_serves_other_values_of_the_same_shapes(cache):
    def fn(lobe, x, n):  # not jitted: cached_compile compiles it
        return make_fn()(lobe, x, n)

    program = _aot.cached_compile("test.lobe", (), fn, *args())
    assert _aot.STATS == {"miss": 1}
    lobe, x, n = args()
    other = (Lobe(jnp.asarray(0.5), jnp.asarray([[2.0, 0.1]])), x + 1.0, n)
    assert_same(program(*other), make_fn()(*other))
    _aot.forget()
    again = _aot.cached_compile("test.lobe", (), fn, *args())
    assert _aot.STATS == {"miss": 1, "hit": 1}
    assert_same(again(*other), make_fn()(*other))


def test_cached_compile_off_compiles_plainly(cache, monkeypatch):
    monkeypatch.setenv("BRDFFIT_CACHE_DIR", "off")
    program = _aot.cached_compile("test.lobe", (), make_fn(), *args())
    assert _aot.STATS == {"plain": 1}
    assert_same(program(*args()), make_fn()(*args()))


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped", "empty"])
def test_a_corrupt_file_is_compiled_again(cache, damage):
    ref = make_fn()(*args())
    _aot.cached_call("test.lobe", (), make_fn(), *args())
    (name,) = files(cache)
    path = cache / name
    raw = path.read_bytes()
    bad = {
        "garbage": b"not an executable",
        "truncated": raw[: len(raw) // 2],
        "flipped": raw[:-10] + bytes(b ^ 0xFF for b in raw[-10:]),
        "empty": b"",
    }[damage]
    path.write_bytes(bad)
    _aot.forget()
    out = _aot.cached_call("test.lobe", (), make_fn(), *args())
    assert _aot.STATS == {"miss": 2}
    assert_same(out, ref)
    assert path.read_bytes()[:20] == raw[:20]  # rewritten: the next process loads it
    _aot.forget()
    assert_same(_aot.cached_call("test.lobe", (), make_fn(), *args()), ref)
    assert _aot.STATS == {"miss": 2, "hit": 1}


def test_an_entry_for_another_key_is_not_served(cache):
    """A file under the right name but holding another key (a digest collision) is ignored."""
    _aot.cached_call("test.lobe", ("a",), make_fn(), *args())
    (first,) = files(cache)
    _aot.cached_call("test.lobe", ("b",), make_fn(), *args(kind="rational"))
    second = next(f for f in files(cache) if f != first)
    os.replace(cache / second, cache / first)  # first's name now holds the rational program
    _aot.forget()
    out = _aot.cached_call("test.lobe", ("a",), make_fn(), *args())
    assert _aot.STATS["miss"] == 3
    assert_same(out, make_fn()(*args()))


def test_an_unwritable_folder_falls_back(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the folder should be")
    monkeypatch.setenv("BRDFFIT_CACHE_DIR", str(blocker))
    _aot.forget()
    _aot.STATS.clear()
    out = _aot.cached_call("test.lobe", (), make_fn(), *args())
    assert _aot.STATS == {"fallback": 1}
    assert_same(out, make_fn()(*args()))


def test_off_disables(cache, monkeypatch):
    monkeypatch.setenv("BRDFFIT_CACHE_DIR", "off")
    assert _aot.cache_dir() is None
    out = _aot.cached_call("test.lobe", (), make_fn(), *args())
    assert _aot.STATS == {"plain": 1}
    assert_same(out, make_fn()(*args()))
    assert not cache.parent.exists() or files(cache.parent) == []


def test_the_folder_follows_the_environment_then_jax(tmp_path, monkeypatch):
    monkeypatch.setenv("BRDFFIT_CACHE_DIR", str(tmp_path))
    assert _aot.cache_dir() == os.path.join(str(tmp_path), "aot")
    monkeypatch.delenv("BRDFFIT_CACHE_DIR")
    jax_dir = jax.config.jax_compilation_cache_dir
    expected = None if not jax_dir else os.path.join(jax_dir, "aot")
    assert _aot.cache_dir() == expected


def test_under_a_transformation_fn_is_called(cache):
    fn = make_fn()
    lobe, x, n = args()

    def loss(a, through_aot):
        lb = eqx.tree_at(lambda m: m.a, lobe, a)
        call = _aot.cached_call if through_aot else lambda name, key, f, *a: f(*a)
        return call("test.lobe", (), fn, lb, x, n)["sum"]

    g = jax.grad(loss)(jnp.asarray(2.0), True)
    assert _aot.STATS == {"plain": 1}
    assert g == jax.grad(loss)(jnp.asarray(2.0), False)
    assert files(cache) == []


def test_lapack_custom_calls_are_stored(cache):
    """lineax's QR solve calls LAPACK (geqrf, ormqr) from the compiled program.

    ``throw=False``: with ``throw=True`` lineax checks the result with a host callback,
    which no stored program can hold (the call then falls back, as a test below shows).
    """
    import lineax as lx

    @jax.jit
    def solve(a, b):
        return lx.linear_solve(lx.MatrixLinearOperator(a), b, lx.QR(), throw=False).value

    a = np.array([[3.0, 1.0], [1.0, 2.0], [0.5, 0.25]])
    b = np.array([1.0, 2.0, 0.5])
    ref = solve(a, b)
    out = _aot.cached_call("test.qr", (), solve, a, b)
    _aot.forget()
    again = _aot.cached_call("test.qr", (), solve, a, b)
    assert _aot.STATS == {"miss": 1, "hit": 1}
    np.testing.assert_allclose(out, ref, rtol=1e-14)  # the same program, compiled again
    np.testing.assert_array_equal(again, out)


def test_a_fresh_process_runs_a_stored_lapack_program(cache):
    """A loaded executable is not lowered, and lowering is where JAX loads LAPACK's
    functions: without the loader's initialisation the second process crashes."""
    script = textwrap.dedent(
        """
        import sys
        import jax
        jax.config.update("jax_enable_x64", True)
        import numpy as np
        from brdffit import _aot

        @jax.jit
        def factor(a):
            return jax.numpy.linalg.cholesky(a)

        out = _aot.cached_call("test.chol", (), factor, np.array([[4.0, 2.0], [2.0, 5.0]]))
        print(dict(_aot.STATS), np.asarray(out).tolist(), "scipy" in sys.modules)
        """
    )
    script_path = cache.parent / "chol_script.py"  # a file: code from -c is not stored
    script_path.write_text(script)
    lines = []
    for _ in range(2):
        run = subprocess.run(
            [sys.executable, str(script_path)],
            capture_output=True,
            text=True,
            env={**os.environ, "BRDFFIT_CACHE_DIR": str(cache.parent)},
        )
        assert run.returncode == 0, run.stderr[-2000:]
        lines.append(run.stdout.strip())
    factor = "[[2.0, 0.0], [1.0, 2.0]]"  # by hand: 2^2 = 4, 2 x 1 = 2, 1 + 2^2 = 5
    assert lines[0].startswith("{'miss': 1} " + factor)
    assert lines[1].startswith("{'hit': 1} " + factor)


def test_a_host_callback_falls_back(cache):
    @jax.jit
    def fn(x):
        return jax.pure_callback(np.sin, jax.ShapeDtypeStruct(x.shape, x.dtype), x) + 1

    out = _aot.cached_call("test.callback", (), fn, np.ones(3))
    assert _aot.STATS == {"fallback": 1}
    np.testing.assert_array_equal(out, np.sin(np.ones(3)) + 1)
    assert files(cache) == []


def test_unkeyable_static_leaf_falls_back(cache):
    fn = eqx.filter_jit(lambda x, f: f(x))
    out = _aot.cached_call("test.fn", (), fn, np.ones(3), jnp.sin)
    assert _aot.STATS == {"fallback": 1}
    np.testing.assert_array_equal(out, np.sin(np.ones(3)))
    assert files(cache) == []


def test_an_edited_source_file_is_a_new_key(cache, tmp_path, monkeypatch):
    """The code fingerprint covers the package that defines fn: an edit never serves stale."""
    pkg = tmp_path / "src" / "aotpkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "ops.py").write_text(
        "import jax\n\n@jax.jit\ndef fn(x):\n    return SCALE * x\n\nSCALE = 2.0\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path / "src"))
    import aotpkg.ops

    x = np.arange(3.0)
    np.testing.assert_array_equal(_aot.cached_call("test.pkg", (), aotpkg.ops.fn, x), 2 * x)
    (pkg / "ops.py").write_text(
        "import jax\n\n@jax.jit\ndef fn(x):\n    return SCALE * x\n\nSCALE = 3.0\n"
    )
    del sys.modules["aotpkg.ops"], sys.modules["aotpkg"]
    import aotpkg.ops  # noqa: F811  (a new process would import the edited file)

    _aot.forget()
    np.testing.assert_array_equal(_aot.cached_call("test.pkg", (), aotpkg.ops.fn, x), 3 * x)
    assert _aot.STATS == {"miss": 2}


# flat and gouraud go through the same helper and rasterizer as phong; each mode here
# costs two compilations of the shader (the stored one and the plain one).
@pytest.mark.parametrize("shading", ["phong", "exact"])
def test_renders_through_the_disk_cache_are_identical(cache, monkeypatch, shading):
    model = bf.CookTorrance(kd=0.1, ks=0.8, m=0.2, eta=1.6)
    ref = np.asarray(bf.render(model, shading, "uv-sphere", tessellation=8, size=24))
    assert _aot.STATS["miss"] == 1
    _aot.forget()
    out = np.asarray(bf.render(model, shading, "uv-sphere", tessellation=8, size=24))
    assert _aot.STATS["hit"] == 1
    assert not np.any(np.isnan(out))
    assert np.any(out > 0)
    monkeypatch.setenv("BRDFFIT_CACHE_DIR", "off")
    plain = np.asarray(bf.render(model, shading, "uv-sphere", tessellation=8, size=24))
    np.testing.assert_array_equal(out, plain)
    np.testing.assert_array_equal(ref, plain)


@pytest.mark.parametrize("x64", [True, False])
def test_a_second_process_hits(cache, x64):
    """A real fresh process finds the executable the first wrote, and computes the same image.
    Without x64 (the CLI's setting) the parameters are float64 numpy arrays, as a fit's JSON
    gives them, and JAX traces them as float32: that too is a hit."""
    script = textwrap.dedent(
        f"""
        import jax
        jax.config.update("jax_enable_x64", {x64})
        import numpy as np
        import brdffit as bf
        from brdffit import _aot
        model = bf.Lambert(kd=np.asarray([0.2, 0.5, 0.8], np.float64))
        img = np.asarray(bf.render(model, "exact", size=16))
        np.save(__import__("sys").argv[1], img)
        print(dict(_aot.STATS))
        """
    )
    outs = []
    for k in range(2):
        path = cache.parent / f"img{k}.npy"
        run = subprocess.run(
            [sys.executable, "-c", script, str(path)],
            capture_output=True,
            text=True,
            env={**os.environ, "BRDFFIT_CACHE_DIR": str(cache.parent)},
            check=True,
        )
        outs.append((run.stdout.strip(), np.load(path)))
    assert outs[0][0] == "{'miss': 1}"
    assert outs[1][0] == "{'hit': 1}"
    np.testing.assert_array_equal(outs[0][1], outs[1][1])


def test_prefetch_loads_what_cached_compile_then_takes(cache):
    def fn(lobe, x, n):
        return make_fn()(lobe, x, n)

    _aot.prefetch("test.lobe", (), fn, *args())  # no file yet: nothing happens
    assert files(cache) == [] and _aot.STATS == {}
    _aot.cached_compile("test.lobe", (), fn, *args())
    _aot.forget()
    _aot.STATS.clear()
    _aot.prefetch("test.lobe", (), fn, *args())  # loads in a thread
    for thread in threading.enumerate():
        if thread.name.startswith("brdffit-aot-"):
            thread.join()
    (stored,) = files(cache)
    os.remove(cache / stored)  # what is served now can only be what the prefetch loaded
    program = _aot.cached_compile("test.lobe", (), fn, *args())
    assert _aot.STATS == {"hit": 1}  # without the prefetch: a miss, and a new file
    assert files(cache) == []
    assert_same(program(*args()), make_fn()(*args()))
    _aot.prefetch("test.lobe", (), fn, *args(size=7))  # another shape, no file: nothing
    assert files(cache) == [] and _aot.STATS == {"hit": 1}


def test_a_program_from_jax_s_persistent_cache_is_stored_so_that_it_runs(tmp_path):
    """JAX's persistent cache beside ours (as the CLI sets it), and our file deleted while
    JAX's entry stays: the next process gets the program from JAX's cache, and what it then
    stores must run in a third process. An executable loaded from JAX's cache and
    serialised again lost its compiled functions: the third process aborted."""
    script = textwrap.dedent(
        f"""
        import jax
        jax.config.update("jax_compilation_cache_dir", {str(tmp_path / "jax")!r})
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
        import numpy as np
        import brdffit as bf
        from brdffit import _aot
        model = bf.GGXConductor(0.2, np.array([0.2, 0.4, 1.4]), np.array([3.4, 2.4, 1.8]))
        img = np.asarray(bf.render(model, "exact", size=16))
        np.save(__import__("sys").argv[1], img)
        print(dict(_aot.STATS))
        """
    )
    env = {**os.environ, "BRDFFIT_CACHE_DIR": str(tmp_path)}
    outs = []
    for k in range(3):
        if k == 1:
            shutil.rmtree(tmp_path / "aot")  # ours gone, JAX's entry kept
        path = tmp_path / f"img{k}.npy"
        run = subprocess.run(
            [sys.executable, "-c", script, str(path)], capture_output=True, text=True, env=env
        )
        assert run.returncode == 0, run.stderr[-2000:]
        outs.append((run.stdout.strip(), np.load(path)))
    assert [o for o, _ in outs] == ["{'miss': 1}", "{'miss': 1}", "{'hit': 1}"]
    for _, img in outs[1:]:
        np.testing.assert_array_equal(img, outs[0][1])
    assert np.max(outs[0][1]) > 0
