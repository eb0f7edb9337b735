"""The names that load on first use: what a fresh process imports, and what each name is."""

import ast
import importlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import hemisphere_grid

import brdffit as bf

SRC = Path(bf.__file__).resolve().parent


def _fresh(code: str, **env: str) -> dict:
    """Run ``code`` in a new interpreter (``env`` added to the environment); it prints one
    JSON object, which is returned."""
    run = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, env={**os.environ, **env})  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_rendering_a_fit_does_not_import_the_fitter(tmp_path):
    """import brdffit, read a fit's JSON and render it: optimistix and the solver stay out."""
    path = tmp_path / "fit.json"
    w, _ = hemisphere_grid(6, 8)
    wi, wo = np.repeat(w, len(w), 0), np.tile(w, (len(w), 1))
    kd = np.array([0.3, 0.4, 0.5])
    bf.fit(bf.Samples(wi, wo, np.tile(kd / np.pi, (len(wi), 1))), "lambert").to_json(path)
    out = _fresh(f"""
        import json, sys
        import brdffit as bf
        after_import = sorted(m for m in ("optimistix", "lineax", "brdffit.fit", "brdffit.select")
                              if m in sys.modules)
        model = bf.FitResult.from_json({str(path)!r}).model
        bf.render(model, "exact", size=8)
        after_render = sorted(m for m in ("optimistix", "lineax", "brdffit.fit._solver",
                                          "brdffit.select") if m in sys.modules)
        print(json.dumps({{"import": after_import, "render": after_render,
                           "model": type(model).__name__}}))
        """)
    assert out == {"import": [], "render": [], "model": "Lambert"}


def test_a_subpackage_import_does_not_hide_the_function_of_its_name():
    out = _fresh("""
        import json
        import brdffit.fit._solve, brdffit.select._select  # binds the subpackages' names
        import brdffit as bf
        from brdffit import fit, select
        print(json.dumps([type(bf.fit).__name__, bf.fit.__module__, fit is bf.fit,
                          bf.select.__module__, select is bf.select,
                          bf.fit_many.__module__, bf.Selection.__name__]))
        """)
    assert out == ["function", "brdffit.fit._fit", True, "brdffit.select._select", True,
                   "brdffit.fit._many", "Selection"]  # fmt: skip


@pytest.mark.parametrize("package", [bf] + [importlib.import_module(f"brdffit.{p}")
                                             for p in ("fit", "io")],
                         ids=["brdffit", "fit", "io"])  # fmt: skip
def test_every_static_import_is_a_name_of_the_package(package):
    """Each name that a package's ``if TYPE_CHECKING`` block imports (what the docs and type
    checkers read) is, at run time, the very object of the module it names."""
    tree = ast.parse(Path(package.__file__).read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If)
                 and ast.unparse(n.test) == "typing.TYPE_CHECKING")  # fmt: skip
    static = [(a.asname or a.name, n.module, a.name) for n in block.body for a in n.names]
    assert len(static) > 10 and set(name for name, _, _ in static) <= set(dir(package))
    for name, module, attr in static:
        if module is None:  # ``from . import merl``: the submodule itself
            assert getattr(package, name) is importlib.import_module(f"{package.__name__}.{attr}")
        else:
            owner = importlib.import_module(f"{package.__name__}.{module}")
            assert getattr(package, name) is getattr(owner, attr), name


def test_import_and_version_do_not_load_jax():
    """``import brdffit`` and ``brdffit --version`` load neither JAX nor equinox (the CLI's
    parser reads NumPy); the registry finds the built-in models with no import of them."""
    out = _fresh("""
        import contextlib, io, json, sys
        import brdffit as bf
        from brdffit.cli import main
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed), contextlib.suppress(SystemExit):
            main(["--version"])
        heavy = sorted(m for m in ("jax", "numpy", "equinox") if m in sys.modules)
        names = bf.model_names()
        print(json.dumps({"import": heavy, "ggx": "ggx" in names,
                          "lambert": bf.model_class("lambert").__name__,
                          "after": "jax" in sys.modules, "version": printed.getvalue().strip()}))
        """)
    assert out == {"import": ["numpy"], "ggx": True, "lambert": "Lambert", "after": True,
                   "version": f"brdffit {bf.__version__}"}  # fmt: skip


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        bf.no_such_name  # noqa: B018
    with pytest.raises(AttributeError, match="brdffit.fit"):
        sys.modules["brdffit.fit"].no_such_name  # noqa: B018


def test_the_registry_imports_every_module_that_registers_a_model():
    # model_class() imports the built-in models from a list; a module that registers a
    # model and is missing from it would be found by no lookup in a fresh process
    registering = {
        f".{path.stem}"
        for path in SRC.glob("*.py")
        if any(
            isinstance(node, ast.Name) and node.id == "register_model"
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        )
        and path.stem not in ("_registry", "__init__")
    }
    from brdffit import _registry

    assert registering == set(_registry._BUILTIN)


def test_a_fit_from_stored_programs_does_not_import_optimistix(tmp_path):
    # the second process loads both fit programs from the disk cache: optimistix is
    # imported only to trace one (brdffit.fit._program)
    code = """
        import json, sys
        import numpy as np
        import brdffit as bf
        t = np.linspace(0.0, 1.2, 64)
        wi = np.tile([[0.0, 0.0, 1.0]], (64, 1))
        wo = np.stack([np.sin(t), 0 * t, np.cos(t)], 1)
        f = np.tile(np.array([0.5, 0.4, 0.3]) / np.pi, (64, 1))
        r = bf.fit(bf.Samples(wi, wo, f), "lambert", dtype=np.float32)
        loaded = {m: m in sys.modules for m in ("optimistix", "lineax")}
        print(json.dumps({**loaded, "kd": np.asarray(r.model.kd).tolist(),
                          "converged": bool(r.converged)}))
        """  # fmt: skip
    runs = [_fresh(code, BRDFFIT_CACHE_DIR=str(tmp_path)) for _ in range(2)]
    assert runs[0]["optimistix"] and runs[0]["lineax"]  # the first traces both programs
    assert not runs[1]["optimistix"] and not runs[1]["lineax"]
    for out in runs:
        assert out["converged"]
        np.testing.assert_allclose(out["kd"], [0.5, 0.4, 0.3], rtol=1e-5)


def test_reading_a_table_does_not_import_the_renderer(tmp_path):
    path = tmp_path / "t.csv"
    w, _ = hemisphere_grid(4, 4)
    bf.save(bf.Samples(w, w[::-1], np.full((len(w), 3), 0.1)), path)
    out = _fresh(f"""
        import json, sys
        import brdffit as bf
        n = len(bf.load({str(path)!r}).wi)
        heavy = ("brdffit.render", "OpenEXR", "brdffit.io._obj")
        print(json.dumps({{"n": n, "loaded": sorted(m for m in heavy if m in sys.modules)}}))
        """)  # fmt: skip
    assert out == {"n": len(w), "loaded": []}


def test_reading_a_table_and_building_a_scene_compile_nothing(tmp_path):
    """Host data go to the device with device_put and a reader's angles become directions
    in NumPy: outside jit, jnp.asarray and every jnp operation compile a program per
    shape, which a fresh process would load from the disk cache one by one. The
    directions read back are the ones written."""
    path = tmp_path / "t.csv"
    w, _ = hemisphere_grid(4, 4)
    bf.save(bf.Samples(w, w[::-1], np.full((len(w), 3), 0.1)), path)
    out = _fresh(f"""
        import json, logging
        import jax
        import numpy as np
        jax.config.update("jax_log_compiles", True)
        compiled = []
        class Count(logging.Handler):
            def emit(self, record):
                if record.getMessage().startswith("Compiling"):
                    compiled.append(record.getMessage()[:40])
        for name in ("jax._src.dispatch", "jax._src.interpreters.pxla"):
            logging.getLogger(name).addHandler(Count())
            logging.getLogger(name).setLevel(logging.WARNING)
        import brdffit as bf
        s = bf.load({str(path)!r})
        bf.default_scene()
        bf.uv_sphere(8)
        print(json.dumps({{"compiled": compiled, "wi": np.asarray(s.wi).tolist(),
                          "types": [type(s.wi).__name__, type(s.values).__name__]}}))
        """)  # fmt: skip
    assert out["compiled"] == []
    assert out["types"] == ["ArrayImpl", "ArrayImpl"]
    np.testing.assert_allclose(out["wi"], w, atol=1e-6)  # float32 in the fresh process


def test_the_clis_xla_flags_are_ones_this_jaxlib_accepts():
    """XLA aborts a process on a flag it does not know: the CLI's default flags name the
    older loop emitters only on a jaxlib that has them, and a fresh process run with
    exactly those flags fits a table (Lambert's kd comes back)."""
    from importlib.metadata import version

    from brdffit.cli import xla_flags

    jaxlib = tuple(int(x) for x in version("jaxlib").split(".")[:2])
    flags = xla_flags()
    assert ("--xla_cpu_use_fusion_emitters=false" in flags) == (jaxlib >= (0, 10))
    out = _fresh("""
        import json
        import numpy as np
        import brdffit as bf
        w = np.array([[0, 0, 1], [0.6, 0, 0.8], [0, 0.6, 0.8], [-0.6, 0, 0.8]], np.float32)
        wi, wo = np.repeat(w, 4, 0), np.tile(w, (4, 1))
        fit = bf.fit(bf.Samples(wi, wo, np.full((16, 3), 0.25 / np.pi, np.float32)), "lambert")
        print(json.dumps({"kd": float(np.asarray(fit.params["kd"]).reshape(-1)[0])}))
        """, XLA_FLAGS=flags, JAX_COMPILATION_CACHE_DIR="", BRDFFIT_CACHE_DIR="off")
    assert abs(out["kd"] - 0.25) < 1e-5
