"""The MERL BRDF grid (Matusik et al. 2003), public: shape, scale and the cell index mappings.

For code that builds or reads MERL tables cell by cell (``data_synth`` writes
``.binary`` files through these). The single definition, with the formulas, is in
``brdffit._merl_table``; :class:`brdffit.MerlTable` evaluates a table as a BRDF.

- :data:`MERL_SHAPE` ``(90, 90, 180)`` cells along ``(theta_h, theta_d, phi_d)``;
  :data:`MERL_CELLS` cells per channel; a stored value times :data:`MERL_SCALE`
  (R, G, B) is ``f`` in sr^-1; :data:`MERL_INVALID` marks a cell below the horizon.
- :func:`dirs_to_index` and :func:`flat_index`: directions or Rusinkiewicz angles to
  the flat cell index ``i_phi + 180 i_d + 180*90 i_h``.
- :func:`cell_centre_angles` and :func:`cell_centre_dirs`: flat indices back to the
  cells' centres; :func:`above_horizon` masks the cells whose centre is above it.
- :func:`cell_solid_angle`: the measure of the direction pairs each cell stands for, the
  weight that makes a sum over cells an integral over ``(wi, wo)``.
"""

from ._merl_table import (
    MERL_CELLS as MERL_CELLS,
    MERL_INVALID as MERL_INVALID,
    MERL_SCALE as MERL_SCALE,
    MERL_SHAPE as MERL_SHAPE,
    above_horizon as above_horizon,
    cell_centre_angles as cell_centre_angles,
    cell_centre_dirs as cell_centre_dirs,
    cell_solid_angle as cell_solid_angle,
    dirs_to_index as dirs_to_index,
    flat_index as flat_index,
)
