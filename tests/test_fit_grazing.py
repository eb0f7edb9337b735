"""Grazing cells dominate a full-domain fit; the default 80° domain removes the distortion.

The V-cavity Cook-Torrance diverges as 1/(cos_i cos_o) where theta_d nears 90°, while
measured (MERL-derived) tables stay bounded there (about 11 sr^-1 at cos_i = 0.015,
cos_o = 0.003, where a published fit predicts thousands).
"""

import numpy as np
from _fit_cases import max_rel_error, measure, ngan

import brdffit


def _grazing_table():
    truth = ngan("black-soft-plastic")  # published Ngan 2005 parameters, m = 0.325
    base = measure(truth)
    wi, wo = np.asarray(base.wi), np.asarray(base.wo)
    inside = (wi[:, 2] >= np.cos(np.deg2rad(80))) & (wo[:, 2] >= np.cos(np.deg2rad(80)))
    base = base.select(inside)
    # about 1 % extra cells near the grazing specular configuration, bounded as measured
    k = max(1, len(base) // 100)
    t_i = np.arccos(np.linspace(0.012, 0.018, k))
    t_o = np.arccos(np.linspace(0.002, 0.004, k))
    phi = np.linspace(-1e-4, 1e-4, k)  # in the plane of incidence: h stays near the normal
    gi = brdffit.spherical_to_dir(t_i, np.zeros(k))
    go = brdffit.spherical_to_dir(t_o, np.pi + phi)
    model_there = np.asarray(truth(gi, go))
    bounded = np.minimum(model_there, 11.0)
    table = brdffit.Samples(
        np.concatenate([np.asarray(base.wi), np.asarray(gi)]),
        np.concatenate([np.asarray(base.wo), np.asarray(go)]),
        np.concatenate([np.asarray(base.values), bounded]),
    )
    return truth, table, len(base), model_there


def test_grazing_cells_carry_most_of_the_squared_error():
    truth, table, n_inside, model_there = _grazing_table()
    assert model_there.max() > 1000  # the published fit predicts thousands of sr^-1 there
    r = (np.asarray(truth(table.wi, table.wo)) - np.asarray(table.values)) * np.asarray(
        table.wi[:, 2:3]
    )
    share = np.sum(r[n_inside:] ** 2) / np.sum(r**2)
    frac = (len(table) - n_inside) / len(table)
    assert frac < 0.011 and share > 0.99  # 1 % of the cells, > 99 % of the squared error


def test_default_domain_removes_the_distortion():
    truth, table, _, _ = _grazing_table()
    full = brdffit.fit(table, max_theta=90.0, multistart=1)
    default = brdffit.fit(table, multistart=1)
    assert max_rel_error(full, truth) > 0.05  # the few grazing cells pull every parameter
    assert max_rel_error(default, truth) < 1e-6  # exact data inside 80°: exact recovery
    assert default.max_theta == 80.0 and full.max_theta == 90.0
