"""Compiled programs on disk, so that a fresh process skips tracing, lowering and compiling.

:func:`cached_call` runs a jitted function through an XLA executable kept on disk
(:func:`cached_compile` returns it, for callers that time the loading). The first
process to call it with a given key traces, lowers and compiles the function once,
serialises the executable (:mod:`jax.experimental.serialize_executable`) and writes
it atomically; every later process deserialises it and runs it. Loading an executable
is what JAX's persistent compilation cache does on a hit; this path also skips the
tracing and the lowering of the program that such a hit still needs.

Where the files go: ``$BRDFFIT_CACHE_DIR/aot``, or ``aot`` inside JAX's
``jax_compilation_cache_dir`` when that is set (the CLI sets it). With neither, or
with ``BRDFFIT_CACHE_DIR=off``, :func:`cached_call` is the plain jitted call.

The key of an executable holds everything that can change the program:

- the caller's ``name`` and ``key`` (its static configuration and code version);
- a content hash of the Python source of the top-level package of ``fn`` and of
  every pytree node type in the arguments (:func:`fingerprint`), so that an edited
  source file is never served a stale program (code without a source file, such as
  ``python -c``, is not stored at all);
- the jax and jaxlib versions, the default backend and the config flags that change
  tracing (x64, promotion rules, matmul precision, PRNG);
- what the compiled code depends on: ``XLA_FLAGS``, the backend's platform version,
  the machine and, on Linux, the CPU's feature flags (XLA compiles for the host CPU);
- the argument pytree structure (with qualified node type names and static fields),
  the shape, traced dtype and weak type of every array leaf, and the value of every non-array
  leaf (which, as in ``eqx.filter_jit``, is static).

A file stores its full key beside a checksum of the executable; an entry whose key
text or checksum does not match is ignored and rewritten. Any failure on the way (no
cache folder, an unserialisable output pytree, a host callback, a disk error, a
corrupt file, a call under a JAX transformation) falls back to calling ``fn`` itself.
A file is read with :mod:`pickle`, as JAX's own executable serialisation is: the cache
folder must be writable only by its user, like JAX's persistent cache.

This module imports only :mod:`brdffit._jit` from brdffit, so any layer may use it.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import hashlib
import importlib.util
import logging
import os
import pickle
import platform
import re
import struct
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from typing import Any

import jax
import numpy as np
from jax.experimental import serialize_executable

from ._jit import is_array, rebuild

__all__ = [
    "cached_call",
    "cached_compile",
    "cache_dir",
    "fingerprint",
    "forget",
    "prefetch",
    "STATS",
]

_log = logging.getLogger(__name__)

#: File layout version; bump it when the layout below changes.
_MAGIC = b"brdffit-aot 2\n"

#: Counts of what :func:`cached_call` did in this process: ``"hit"`` (an executable
#: loaded from disk), ``"miss"`` (compiled and written), ``"memo"`` (already loaded in
#: this process), ``"plain"`` (no cache folder, or called under a transformation) and
#: ``"fallback"`` (the disk path failed; ``fn`` ran instead).
STATS: collections.Counter = collections.Counter()

#: digest -> the loaded executable (a ``jax.stages.Compiled``), or None where the disk path failed.
_MEMO: dict[str, Callable | None] = {}
_FINGERPRINTS: dict[str, str] = {}
#: digest -> the event a :func:`prefetch` thread sets once it has put its load in _MEMO.
_LOADING: dict[str, threading.Event] = {}
#: digests that a prefetch loaded and no call has used yet (their first use is a "hit")
_PREFETCHED: set[str] = set()
_LOADING_LOCK = threading.Lock()

#: Non-array leaves whose repr is their value: only these may be baked into a key.
_PLAIN = (type(None), bool, int, float, complex, str, bytes, np.dtype)

#: JAX config flags that change what tracing produces.
_FLAGS = (
    "jax_enable_x64",
    "jax_numpy_rank_promotion",
    "jax_numpy_dtype_promotion",
    "jax_default_matmul_precision",
    "jax_default_prng_impl",
)


class _Unkeyable(Exception):
    """The arguments hold something whose value a key cannot name exactly."""


def cache_dir() -> str | None:
    """The folder of the exports, or ``None`` when the disk path is off."""
    env = os.environ.get("BRDFFIT_CACHE_DIR")
    if env == "off":
        return None
    base = env or jax.config.jax_compilation_cache_dir
    if not base or "://" in base:  # a remote compilation cache is not a local folder
        return None
    return os.path.join(base, "aot")


def fingerprint(package: str) -> str:
    """Hex digest of the ``.py`` sources of top-level package (or module) ``package``.

    Computed once per process. ``"__main__"`` is the script's file.

    Raises:
        ValueError: no Python source is found for ``package`` (code given with
            ``python -c`` or typed at the prompt, a module without ``.py`` files).
    """
    top = package.split(".")[0]
    if top not in _FINGERPRINTS:
        root, files = _sources(top)
        digest = hashlib.sha256(top.encode())
        for path in files:
            digest.update(os.path.relpath(path, root).encode() + b"\0")
            with open(path, "rb") as fh:
                digest.update(hashlib.sha256(fh.read()).digest())
        _FINGERPRINTS[top] = digest.hexdigest()
    return _FINGERPRINTS[top]


def _sources(top: str) -> tuple[str, list[str]]:
    """The folder and the sorted ``.py`` files of top-level package or module ``top``."""
    mod = sys.modules.get(top)
    try:
        spec = getattr(mod, "__spec__", None) or importlib.util.find_spec(top)
    except (ImportError, ValueError):  # __main__ of python -c has no spec
        spec = None
    if spec is not None and spec.submodule_search_locations:
        roots = list(spec.submodule_search_locations)
        files = sorted(
            os.path.join(d, f)
            for root in roots
            for d, _, names in os.walk(root)
            for f in names
            if f.endswith(".py")
        )
        if files:
            return roots[0], files
    origin = spec.origin if spec is not None else getattr(mod, "__file__", None)
    if origin and origin.endswith(".py") and os.path.isfile(origin):
        return os.path.dirname(origin), [origin]
    raise ValueError(f"no Python source found for {top!r}")


def forget() -> None:
    """Drop what this process has loaded, as a fresh process starts (the files stay)."""
    for event in list(_LOADING.values()):
        event.wait()
    _MEMO.clear()
    _PREFETCHED.clear()
    _FINGERPRINTS.clear()


def cached_call(name: str, key: Any, fn: Callable, *args):
    """``fn(*args)``, through an executable on disk of ``fn`` compiled for these arguments.

    Args:
        name: what the function is, for the file name (letters, digits, ``._-``).
        key: the static configuration and code version that ``fn``'s program depends
            on beyond its arguments, e.g. a tuple of strings and numbers, and a
            :func:`fingerprint` of each package ``fn`` calls into that is neither its
            own nor that of an argument's type (such as ``"optimistix"``). Its ``repr``
            must name its value exactly.
        fn: a jitted function (``jax.jit`` or :func:`brdffit._jit.filter_jit`); it is
            what runs when the disk path is off or fails, and what is compiled otherwise.
        *args: pytrees; array leaves (jax or numpy arrays and scalars) are the compiled
            function's inputs, every other leaf is static and part of the key.

    Returns:
        What ``fn(*args)`` returns. The outputs must be arrays in tuples, lists or
        dicts for the executable's output structure to serialise; other outputs fall
        back to ``fn``.

    Under a JAX transformation (``grad``, ``vmap``, an outer ``jit``) the arguments are
    tracers, and ``fn`` is called directly. The stored program has no derivative
    rule of its own: differentiate ``fn``, not this call.
    """
    leaves, treedef = jax.tree_util.tree_flatten(args)
    if any(isinstance(x, jax.core.Tracer) for x in leaves):
        STATS["plain"] += 1
        return fn(*args)
    call, dynamic, digest = _resolve(name, key, fn, leaves, treedef)
    if call is not None:
        try:
            return call(*[x for x, d in zip(leaves, dynamic, strict=True) if d])
        except Exception as err:
            _log.info("aot %s: call failed (%s: %s); plain call", name, type(err).__name__, err)
            _MEMO[digest] = None
            STATS["fallback"] += 1
    return fn(*args)


def cached_compile(name: str, key: Any, fn: Callable, *args) -> Callable:
    """``fn`` compiled for arguments like ``args``, through an executable on disk.

    ``name``, ``key`` and ``args`` are as in :func:`cached_call`; ``fn`` may be any
    jittable function of ``args``. Returns ``program`` with ``program(*a) == fn(*a)``
    for every ``a`` of the same pytree structure, shapes, dtypes and static leaves as
    ``args`` (it does not check them). The loading or compilation happens here, so that
    a caller can time it; when the disk path is off or fails, ``program`` is ``fn``
    jitted and compiled the plain way (against JAX's persistent cache when that is on).
    """
    leaves, treedef = jax.tree_util.tree_flatten(args)
    dynamic = [is_array(x) for x in leaves]
    inputs = [x for x, d in zip(leaves, dynamic, strict=True) if d]
    compiled, _, _ = _resolve(name, key, fn, leaves, treedef)
    if compiled is None:
        compiled = jax.jit(_flat(fn, treedef, leaves, dynamic)).lower(*inputs).compile()

    def program(*a):
        flat = jax.tree_util.tree_leaves(a)
        return compiled(*[x for x, d in zip(flat, dynamic, strict=True) if d])

    return program


def prefetch(name: str, key: Any, fn: Callable, *args) -> None:
    """Start loading the stored executable that :func:`cached_compile` would return for
    these arguments, in a thread, if its file is there; return at once.

    A caller that knows the shapes of a later program (the fit's solve, while its guess
    runs) overlaps the load with its own work. Nothing is compiled here: without a file,
    or under a transformation, it does nothing.
    """
    leaves, treedef = jax.tree_util.tree_flatten(args)
    folder = cache_dir()
    if folder is None or any(isinstance(x, jax.core.Tracer) for x in leaves):
        return
    dynamic = [is_array(x) for x in leaves]
    try:
        text, digest, path = _keyed(folder, name, key, fn, treedef, leaves, dynamic)
    except _Unkeyable:
        return
    with _LOADING_LOCK:
        if digest in _MEMO or digest in _LOADING or not os.path.exists(path):
            return
        done = _LOADING[digest] = threading.Event()
    inputs = [x for x, d in zip(leaves, dynamic, strict=True) if d]

    def load():
        try:
            compiled = _load(path, text, inputs)
        except Exception as err:  # _resolve tries again, and reports
            _log.info("aot %s: prefetch failed (%s: %s)", name, type(err).__name__, err)
            compiled = None
        with _LOADING_LOCK:
            if compiled is not None:
                _MEMO[digest] = compiled
                _PREFETCHED.add(digest)
            del _LOADING[digest]
        done.set()

    threading.Thread(target=load, daemon=True, name=f"brdffit-aot-{name}").start()


def _keyed(folder, name, key, fn, treedef, leaves, dynamic) -> tuple[str, str, str]:
    """``(key text, digest, file path)`` of the stored program; raises ``_Unkeyable``."""
    text = _key_text(name, key, fn, treedef, leaves, dynamic)
    digest = hashlib.sha256(text.encode()).hexdigest()
    return text, digest, os.path.join(folder, f"{_safe(name)}-{digest[:32]}.xla")


def _safe(name: str) -> str:
    """``name`` with only the characters a file name may hold."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", name)


def _resolve(name, key, fn, leaves, treedef):
    """``(call, dynamic, digest)``: the executable for these arguments, or None."""
    dynamic = [is_array(x) for x in leaves]
    folder = cache_dir()
    if folder is None:
        STATS["plain"] += 1
        return None, dynamic, None
    try:
        text, digest, path = _keyed(folder, name, key, fn, treedef, leaves, dynamic)
    except _Unkeyable as err:
        _log.info("aot %s: not keyable (%s); plain call", name, err)
        STATS["fallback"] += 1
        return None, dynamic, None
    with _LOADING_LOCK:
        loading = _LOADING.get(digest)
    if loading is not None:  # a prefetch is loading it: wait, rather than load it twice
        loading.wait()
    if digest in _MEMO:
        if digest in _PREFETCHED:
            _PREFETCHED.discard(digest)
            STATS["hit"] += 1
        else:
            STATS["memo" if _MEMO[digest] is not None else "fallback"] += 1
        return _MEMO[digest], dynamic, digest
    inputs = [x for x, d in zip(leaves, dynamic, strict=True) if d]
    try:
        call = _load(path, text, inputs)
        if call is None:
            call = _compile(path, text, digest, fn, treedef, leaves, dynamic, name)
            STATS["miss"] += 1
        else:
            STATS["hit"] += 1
    except Exception as err:  # any failure of the disk path: the plain call
        _log.info("aot %s: %s: %s; plain call", name, type(err).__name__, err)
        STATS["fallback"] += 1
        call = None
    _MEMO[digest] = call
    return call, dynamic, digest


def _traced_dtype(x) -> np.dtype:
    """The dtype JAX traces array ``x`` at (float64 is float32 without x64)."""
    return jax.dtypes.canonicalize_dtype(x.dtype)


def _type_name(t: type) -> str:
    return f"{t.__module__}.{t.__qualname__}"


def _describe(treedef, types: set) -> str:
    """The structure of ``treedef`` with qualified node type names and their static data."""
    data = treedef.node_data()
    if data is None:
        return "*"
    node_type, aux = data
    types.add(node_type)
    aux_text = repr(aux)
    if " at 0x" in aux_text:  # an object's address: not the same in the next process
        raise _Unkeyable(f"static data of {_type_name(node_type)} is {aux_text}")
    children = ",".join(_describe(c, types) for c in treedef.children())
    return f"{_type_name(node_type)}[{aux_text}]({children})"


def _key_text(name, key, fn, treedef, leaves, dynamic) -> str:
    key_text = repr(key)
    if " at 0x" in key_text:
        raise _Unkeyable(f"key {key_text}")
    types: set = set()
    structure = _describe(treedef, types)
    parts = []
    for x, d in zip(leaves, dynamic, strict=True):
        if d:
            aval = jax.typeof(x) if isinstance(x, jax.Array) else None
            weak = bool(getattr(aval, "weak_type", False))
            parts.append(f"{np.shape(x)}:{_traced_dtype(x)}:{'w' if weak else ''}")
        elif isinstance(x, _PLAIN):
            parts.append(f"={type(x).__name__}:{x!r}")
        else:
            raise _Unkeyable(f"a static leaf of type {_type_name(type(x))}")
    target = getattr(fn, "__wrapped__", fn)
    packages = {getattr(target, "__module__", None) or "", *(t.__module__ for t in types)}
    tops = sorted({p.split(".")[0] for p in packages} - {"", "builtins"})
    try:
        code = ",".join(f"{p}:{fingerprint(p)}" for p in tops)
    except ValueError as err:  # code without a source file cannot be keyed
        raise _Unkeyable(str(err)) from None
    flags = ",".join(f"{f}={getattr(jax.config, f)!r}" for f in _FLAGS)
    env = f"jax {jax.__version__} jaxlib {jax.lib.__version__} {jax.default_backend()} {flags}"
    env += "\n" + _host()
    fn_name = f"{getattr(target, '__module__', '?')}.{getattr(target, '__qualname__', '?')}"
    return "\n".join([name, key_text, fn_name, code, env, structure, ";".join(parts)])


@functools.cache
def _host() -> str:
    """What compiled code depends on beyond JAX: XLA's flags, the backend and the CPU
    (once per process: XLA reads its flags when the backend starts)."""
    client = jax.devices()[0].client
    cpu = ""
    with contextlib.suppress(OSError):
        with open("/proc/cpuinfo") as fh:  # Linux: the feature flags XLA compiles for
            cpu = next((line for line in fh if line.startswith("flags")), "").strip()
    return "\n".join(
        [
            f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')}",
            f"{client.platform} {client.platform_version}",
            f"{platform.machine()} {platform.processor()} {cpu}",
        ]
    )


def _load(path: str, text: str, inputs: list):
    """The executable stored at ``path`` for key ``text``; None if absent or not it."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except FileNotFoundError:
        return None
    blob = _unpack(raw, text)
    if blob is None:
        _log.info("aot: %s is corrupt or for another key; compiling again", path)
        return None
    payload, in_tree, out_tree, lapack = pickle.loads(blob)
    if lapack:
        _initialise_lapack()
    compiled = serialize_executable.deserialize_and_load(payload, in_tree, out_tree)
    avals = jax.tree_util.tree_leaves(compiled.args_info)
    if len(avals) != len(inputs) or any(
        tuple(a.shape) != np.shape(x) or a.dtype != _traced_dtype(x)
        for a, x in zip(avals, inputs, strict=True)
    ):
        _log.info("aot: %s takes other inputs; compiling again", path)
        return None
    return compiled


def _initialise_lapack() -> None:
    """Load LAPACK's functions, which a stored program's LAPACK calls run.

    JAX does this when it lowers a program that calls LAPACK; a deserialised executable
    is not lowered, and without it its first LAPACK call crashes the process.
    Lowering a 1 x 1 Cholesky factorisation is the public way to have it done.
    """
    jax.jit(jax.numpy.linalg.cholesky).lower(jax.ShapeDtypeStruct((1, 1), np.float32))


def _flat(fn, treedef, leaves, dynamic) -> Callable:
    """``fn`` as a function of the array leaves only, the static ones closed over."""
    fixed = [x for x, d in zip(leaves, dynamic, strict=True) if not d]

    def flat(*inputs):
        return fn(*rebuild(treedef, dynamic, inputs, fixed))

    target = getattr(fn, "__wrapped__", fn)
    flat.__name__ = flat.__qualname__ = getattr(target, "__name__", "fn")
    return flat


def _compile(path, text, digest, fn, treedef, leaves, dynamic, name):
    """Compile ``fn`` at these arguments, write the executable, return it.

    An executable that JAX loaded from its persistent cache runs, but serialised again it
    has lost its compiled functions: a later process that ran it aborted ("Function ...
    not found"). So the program is named after the key's digest, which gives it a key of
    its own in JAX's cache too, and where JAX's cache answers anyway (our file deleted, its
    entry kept) it is compiled once more under a name JAX has not seen.
    """
    flat = _flat(fn, treedef, leaves, dynamic)
    label = f"{_safe(name).replace('.', '_').replace('-', '_')}_{digest[:16]}"
    inputs = [x for x, d in zip(leaves, dynamic, strict=True) if d]
    for suffix in ("", f"_{os.getpid()}_{time.monotonic_ns()}"):
        flat.__name__ = flat.__qualname__ = label + suffix
        hits = _jax_cache_hits()
        compiled = jax.jit(flat).lower(*inputs).compile()
        fresh = _jax_cache_hits() == hits
        if fresh:
            break
        _log.info("aot %s: JAX's persistent cache answered; compiling it again", name)
    hlo = compiled.as_text()
    if re.search(r'custom_call_target="[^"]*python[^"]*callback', hlo):
        # a host callback calls into this process's Python objects
        raise ValueError("the program calls back to Python")
    if not fresh:
        return compiled
    lapack = 'custom_call_target="lapack_' in hlo
    payload, in_tree, out_tree = serialize_executable.serialize(compiled)
    blob = pickle.dumps((payload, in_tree, out_tree, lapack), protocol=pickle.HIGHEST_PROTOCOL)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    _write_atomic(path, _pack(text, blob))
    return compiled


#: JAX persistent-cache hits in this thread (:func:`_jax_cache_hits`).
_THREAD = threading.local()


def _count_hit(event: str, **_) -> None:
    if event == "/jax/compilation_cache/cache_hits":
        _THREAD.hits = getattr(_THREAD, "hits", 0) + 1


@functools.cache
def _listen() -> None:
    jax.monitoring.register_event_listener(_count_hit)


def _jax_cache_hits() -> int:
    """How many programs this thread has had from JAX's persistent cache (a compile
    runs in the thread that asks for it, and JAX reports each hit there)."""
    _listen()
    return getattr(_THREAD, "hits", 0)


def _pack(text: str, blob: bytes) -> bytes:
    key = text.encode()
    return _MAGIC + struct.pack("<Q", len(key)) + key + hashlib.sha256(blob).digest() + blob


def _unpack(raw: bytes, text: str) -> bytes | None:
    """The export in ``raw`` if its key is ``text`` and its checksum holds, else None."""
    head = len(_MAGIC) + 8
    if len(raw) < head or not raw.startswith(_MAGIC):
        return None
    (n,) = struct.unpack("<Q", raw[len(_MAGIC) : head])
    key, rest = raw[head : head + n], raw[head + n :]
    if key != text.encode() or len(rest) < 32:
        return None
    checksum, blob = rest[:32], rest[32:]
    return blob if hashlib.sha256(blob).digest() == checksum else None


def _write_atomic(path: str, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then move it onto ``path``."""
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".aot-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
