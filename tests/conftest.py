"""Tests run in float64 unless a test is about float32 (it then passes float32 inputs)."""

import os

os.environ.setdefault("BRDFFIT_CACHE_DIR", "off")
# One XLA thread, as the CLI uses for fits: on 2 shared cores the thread pool's per-op
# barriers cost more than they save at test sizes.
os.environ.setdefault(
    "XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
)

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
# computations inline, as the CLI runs them (brdffit.cli.configure_jax)
jax.config.update("jax_cpu_enable_async_dispatch", False)
