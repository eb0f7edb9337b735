"""Shared synthetic tables for the fitter tests (one geometry, so shapes repeat)."""

import functools

import numpy as np

import brdffit
import data_synth

N = 1000


@functools.cache
def geometry():
    return data_synth.half_vector_dense(N, seed=0)


def measure(model, noise=None, seed=0):
    return data_synth.synthesize(model, geometry(), noise=noise, seed=seed)


def ngan(name):
    """A published Ngan 2005 fit with the full dielectric Fresnel (this package's default)."""
    return brdffit.ngan2005(fresnel="dielectric")[name]


def values(model, names):
    return {k: np.asarray(getattr(model, k), np.float64) for k in names}


def max_rel_error(result, model):
    return max(
        float(np.max(np.abs(np.asarray(result.params[k]) - v) / np.abs(v)))
        for k, v in values(model, result.params).items()
    )
