"""Tests run in float64 unless a test is about float32 (it then passes float32 inputs)."""

import os

os.environ.setdefault("BRDFFIT_CACHE_DIR", "off")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
