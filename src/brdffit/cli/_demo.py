"""Show the toolkit on an embedded default: a named material's BRDF along an in-plane scan.

Prints Cook-Torrance and Phong values of the material (gold by default) with the
light at 30 degrees and the detector swept through the plane of incidence.
"""

from __future__ import annotations

HELP = "run the main job on an embedded default material"


def add_arguments(parser) -> None:
    parser.add_argument("--material", default="gold", help="named material (default: gold)")
    parser.add_argument(
        "--m", type=float, default=0.2, help="Cook-Torrance roughness (default 0.2)"
    )
    parser.add_argument("--ks", type=float, default=0.5, help="specular weight (default 0.5)")
    parser.add_argument("--theta-i", type=float, default=30.0, help="light angle, degrees")


def run(args) -> int:
    import jax.numpy as jnp
    import numpy as np

    import brdffit as bf

    mat = bf.material(args.material)
    ct = bf.CookTorrance(kd=0.05, ks=args.ks, m=args.m, eta=mat.eta)
    shininess = 2.0 / args.m**2 - 2.0  # Beckmann-equivalent Phong exponent (Walter 2007)
    ph = bf.Phong(kd=0.05, ks=args.ks * mat.f0, shininess=shininess)
    theta_o = np.arange(-80.0, 81.0, 10.0)
    wi = bf.spherical_to_dir(jnp.deg2rad(args.theta_i), 0.0)
    wo = bf.spherical_to_dir(jnp.deg2rad(np.abs(theta_o)), np.where(theta_o < 0, 0.0, np.pi))
    wi = jnp.broadcast_to(wi, wo.shape)
    f_ct, f_ph = np.asarray(ct(wi, wo)), np.asarray(ph(wi, wo))
    print(f"{mat.name}: F0 (r,g,b) = {np.round(mat.f0, 4)}, eta = {np.round(mat.eta, 3)}")
    print(f"in-plane scan, theta_i = {args.theta_i:g} deg, m = {args.m:g}, ks = {args.ks:g}")
    print(f"{'theta_o':>8}  {'CookTorrance r,g,b [1/sr]':>30}  {'Phong r,g,b [1/sr]':>30}")
    for t, a, b in zip(theta_o, f_ct, f_ph, strict=True):
        fa = " ".join(f"{x:9.4f}" for x in a)
        fb = " ".join(f"{x:9.4f}" for x in b)
        print(f"{t:8.0f}  {fa:>30}  {fb:>30}")
    return 0
