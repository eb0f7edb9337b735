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
    """The model's values of the parameters ``names`` (a sum's by namespaced name)."""
    every = model.values()
    return {k: np.asarray(every[k], np.float64) for k in names}


#: Truths of the model family's recovery tests, beside the older models' (REFERENCE §7).
FAMILY = {
    "oren-nayar": brdffit.OrenNayar(kd=[0.2, 0.5, 0.7], sigma=0.35),
    "ashikhmin-shirley": brdffit.AshikhminShirley(
        rd=[0.2, 0.4, 0.1], rs=[0.05, 0.08, 0.1], n=300.0
    ),
    # the published fit of red-plastic (Löw et al. 2012; brdffit/data/low2012_abc_dev16.csv)
    "abc": brdffit.ABC(kd=[0.268, 0.0444, 0.0107], a=[1.0815, 1.0454, 1.0371], b=34.12,
                       c=1.5298, ior=1.6665),  # fmt: skip
    "ggx": brdffit.GGX(kd=[0.1, 0.2, 0.3], ks=[0.5, 0.4, 0.6], alpha=0.12, eta=1.6),
    # gold near 610, 550 and 470 nm
    "ggx-conductor": brdffit.GGXConductor(alpha=0.2, eta=[0.17, 0.42, 1.37], k=[3.4, 2.35, 1.8]),
    "microfacet": brdffit.Microfacet(
        kd=[0.05, 0.1, 0.2], ks=[0.8, 0.7, 0.9], alpha=0.15, f0=[0.04, 0.05, 0.06],
        distribution="beckmann", shadowing="smith-separable", fresnel="schlick", g1="walter",
    ),  # fmt: skip
    "lambert+ggx+ggx": brdffit.Lambert([0.1, 0.2, 0.3])
    + brdffit.GGX(0.0, [0.3, 0.2, 0.4], 0.05, 1.5)
    + brdffit.GGX(0.0, [0.2, 0.2, 0.2], 0.4, 1.5),
}


def max_rel_error(result, model):
    return max(
        float(np.max(np.abs(np.asarray(result.params[k]) - v) / np.abs(v)))
        for k, v in values(model, result.params).items()
    )
