r"""``explore``: a model's parameters on sliders, with its slice, lobe and sphere (Jupyter).

One slider per declared parameter (one per channel of a per-channel parameter) and one
for the light elevation; each move redraws the in-plane slice (:func:`~brdffit.plot.slice`),
the polar lobe (:func:`~brdffit.plot.polar`) and the exact sphere (:func:`brdffit.exact`).
With data, the measured points stay on the slice and the RMSE over the data is shown
live. ipywidgets (the ``explore`` extra) is imported when the sliders are first shown;
without it, or where widgets do not render, the explorer shows its figure as a PNG.

**A frame.** For the model at the sliders' values, one jitted call
(:func:`frame_arrays`) returns

- the in-plane slice ``f(\omega_i, \omega_o(t))`` at the signed angles ``t`` that
  :func:`brdffit.plot.slice` draws (light at ``(theta_i, phi_i = 0)``,
  ``\omega_o(t) = (-\sin t, 0, \cos t)``; the polar lobe is the same times ``cos t``);
- the exact ray-cast sphere :func:`brdffit.exact` (linear radiance);
- the per-channel RMSE of ``f`` (sr^-1) over the data in the domain: samples with
  weight > 0 and ``theta_i, theta_o`` at most ``max_theta``, as the fitter's RMSE.

The model is rebuilt inside the call with :meth:`~brdffit.AbstractBRDF.replace`, so a
slider move changes array values only: no retracing, no recompilation. The slice's
directions are padded to a fixed count so that a new ``theta_i`` does not recompile
either.

**A redraw.** The slider move sets the lines' values and the image and draws them over
the stored background of the axes (blitting on the Agg canvas; the axes themselves are
drawn again only when the values leave their limits), then sends the pixels to the
notebook as a JPEG (the static figure is a PNG). A new ``theta_i`` redraws the views
from scratch (its measured points change).

**Slider ranges** come from each parameter's declared constraint (:mod:`brdffit._parameters`):
a bounded range of width at most 10 is linear over the whole range; a nonlinear
parameter over a wide or open range (a roughness, an exponent, an index of refraction)
is logarithmic over two decades either side of its value, inside its range; any other
open range is linear from its lower end to four times the value.
"""

from __future__ import annotations

import base64
import io
import math
import os
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from .._jit import filter_jit
from .._models import AbstractBRDF, with_values
from .._registry import model_from_dict
from .._samples import Samples
from ..fit import FitResult
from ..render import default_scene, exact, to_srgb8
from ._polar import polar
from ._slice import log_limits, slice
from ._style import new_figure

#: Slice directions per frame (the plot's grid, padded with the normal).
SLICE_SLOTS = 1024
#: Steps across a slider's range.
SLIDER_STEPS = 200
#: Headroom of the axes above the values at a full redraw (log axis, linear axis).
HEADROOM_LOG = 10.0
HEADROOM = 1.5
#: JPEG quality of the frames a move sends to the notebook.
JPEG_QUALITY = 92
#: Figure size (inches) and resolution of the redrawn figure.
FIGSIZE = (13.0, 4.0)
DPI = 80


@dataclass(frozen=True)
class SliderSpec:
    """One slider: parameter ``name`` (element ``index`` of a per-channel value, else
    ``None``), shown as ``label``, over ``[lo, hi]`` on a ``"linear"`` or ``"log"`` scale."""

    label: str
    name: str
    index: int | None
    scale: str
    lo: float
    hi: float
    value: float
    doc: str = ""


def slider_range(param, value: float) -> tuple[str, float, float]:
    """``(scale, lo, hi)`` of a parameter's slider (module docstring), including ``value``."""
    c = param.constraint
    lo, hi = float(c.lo), float(c.hi)
    centre = value if value > max(lo, 0.0) else max(param.default, lo * 10.0, 1e-3)
    if (lo > 0 and hi / lo > 100) or (not param.linear and hi - lo > 10):
        a, b = max(lo, centre / 100.0), min(hi, centre * 100.0)
        if lo <= 0 or a <= lo:  # the log scale cannot reach its lower end: stop just above it
            a = max(a, lo + (b - lo) * 1e-6) if lo > 0 else a
        scale = "log"
    elif math.isfinite(lo) and math.isfinite(hi) and hi - lo <= 10:
        scale, a, b = "linear", lo, hi
    else:
        scale, a = "linear", lo
        b = min(hi, lo + max(4 * (value - lo), 4 * (param.default - lo), 1.0))
    if scale == "log" and value > 0:
        a, b = min(a, value), max(b, value)
    elif scale == "linear":
        a, b = min(a, value), max(b, value)
    return scale, float(a), float(b)


def slider_specs(model, channels) -> list[SliderSpec]:
    """One :class:`SliderSpec` per element of every declared parameter of ``model``."""
    specs = []
    values = model.values()
    for name, p in model.parameters().items():
        v = np.asarray(values[name], np.float64)
        for k, x in enumerate(np.atleast_1d(v)):
            if v.ndim == 0:
                label, index = name, None
            else:
                label, index = f"{name}[{channels[k] if k < len(channels) else k}]", k
            scale, lo, hi = slider_range(p, float(x))
            specs.append(SliderSpec(label, name, index, scale, lo, hi, float(x), p.doc))
    return specs


def as_model(model_or_fit) -> tuple[AbstractBRDF, FitResult | None]:
    """``(model, fit or None)`` of a model, a FitResult, a fit JSON's path or dict."""
    obj = model_or_fit
    if isinstance(obj, str | os.PathLike):
        path = os.fspath(obj)
        if not path.lower().endswith(".json"):
            raise ValueError(f"explore: {path}: expected a fit JSON (from 'brdffit fit').")
        obj = FitResult.from_json(path)
    elif isinstance(obj, dict):
        obj = FitResult.from_dict(obj) if "stderr" in obj else model_from_dict(obj)
    if isinstance(obj, FitResult):
        return obj.model, obj
    if not (callable(getattr(obj, "parameters", None)) and callable(getattr(obj, "replace", None))):
        raise ValueError(
            "explore: the first argument must be a model, a FitResult or a fit JSON, "
            f"got {type(obj).__name__}."
        )
    if not obj.parameters():
        raise ValueError(f"explore: the model {obj.name} has no parameters to move.")
    return obj, None


def as_samples(data) -> Samples | None:
    """The data as Samples (files are read with :func:`brdffit.load` first)."""
    if data is None or isinstance(data, Samples):
        return data
    raise ValueError(
        "explore: data must be Samples (read a file with brdffit.load(path), MERL and RGL "
        f"files with n=...), got {type(data).__name__}."
    )


def in_plane(theta_i: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(wi, wo)`` of the slice at signed angles ``x`` (degrees), padded to the slot count."""
    t = np.radians(np.asarray(x, np.float64))
    ti = math.radians(theta_i)
    wi = np.tile([math.sin(ti), 0.0, math.cos(ti)], (SLICE_SLOTS, 1))
    wo = np.tile([0.0, 0.0, 1.0], (SLICE_SLOTS, 1))
    wo[: t.size] = np.stack([-np.sin(t), np.zeros_like(t), np.cos(t)], -1)
    return wi, wo


@filter_jit
def frame_arrays(model, values, wi, wo, data_wi, data_wo, data_values, used, scene, size):
    """``(slice f (S, C), sphere radiance (size, size, C), rmse (C,))`` of the model with
    ``values`` (module docstring); one compiled call per shape."""
    m = model.replace(**values)
    f = m(wi, wo)
    image = exact(m, scene=scene, size=size)
    fd = m(data_wi, data_wo)
    count = jnp.maximum(jnp.sum(used.astype(fd.dtype)), 1.0)
    rmse = jnp.sqrt(jnp.sum(jnp.where(used[:, None], (fd - data_values) ** 2, 0.0), 0) / count)
    return f, image, rmse


def _broadcast_channels(model, n: int):
    """``model`` with its scalar per-channel parameters repeated to ``n`` channels."""
    if n <= 1:
        return model
    values = {
        name: np.repeat(np.asarray(v, np.float64)[None], n)
        for name, v in model.values().items()
        if model.parameters()[name].per_channel and np.ndim(v) == 0
    }
    return with_values(model, values) if values else model


def _peak(a) -> float:
    """The largest finite value of ``a``, 0 when it has none."""
    a = np.asarray(a, np.float64)
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else 0.0


class Explorer:
    """Sliders over a model's parameters and the slice, lobe and sphere they move.

    See :func:`brdffit.explore` for the arguments. Attributes: ``specs`` (the sliders),
    ``samples`` (the data or ``None``), ``figure``; properties ``model``, ``values``,
    ``rmse``, ``theta_i``.
    """

    def __init__(
        self,
        model_or_fit,
        data=None,
        *,
        theta_i: float = 30.0,
        size: int = 128,
        log: bool = True,
        channel=None,
        scene=None,
        max_theta: float | None = None,
    ):
        model, fit = as_model(model_or_fit)
        self.samples = as_samples(data)
        self.fit = fit
        if self.samples is not None:
            channels = tuple(self.samples.channels)
        elif fit is not None:
            channels = tuple(fit.channels)
        else:
            channels = ("r", "g", "b") if model.n_channels == 3 else ("f",) * model.n_channels
        self.channels = channels
        self._base = _broadcast_channels(model, len(channels))
        self._values = {n: np.asarray(v, np.float64) for n, v in self._base.values().items()}
        self.specs = slider_specs(self._base, channels)
        if isinstance(size, bool) or not isinstance(size, int) or size < 8:
            raise ValueError(f"explore: size must be an integer >= 8 pixels, got {size!r}.")
        if not (isinstance(theta_i, int | float) and 0.0 <= theta_i < 90.0):
            raise ValueError(f"explore: theta_i must lie in [0, 90) degrees, got {theta_i!r}.")
        self._theta_i = float(theta_i)
        self.size = size
        self.log = bool(log)
        self.channel = channel
        self.scene = scene if scene is not None else default_scene()
        if max_theta is None:
            max_theta = fit.max_theta if fit is not None else 80.0
        self.max_theta = float(max_theta)
        self._data_arrays()
        self._exposure = None
        self._widget = None
        self._live = False  # sliders built: the RMSE moves to an HTML line
        self._syncing = False
        self.figure = None
        #: Full redraws so far (the others blit the changed artists over the axes).
        self.full_draws = 0
        self._draw_views()

    # -- state ----------------------------------------------------------------------------
    @property
    def model(self) -> AbstractBRDF:
        """The model at the sliders' values (rebuilt on the host)."""
        return with_values(self._base, {n: v.copy() for n, v in self._values.items()})

    @property
    def values(self) -> dict[str, float]:
        """The sliders' values by label, ``theta_i`` included."""
        out = {}
        for s in self.specs:
            v = self._values[s.name]
            out[s.label] = float(v if s.index is None else v[s.index])
        out["theta_i"] = self._theta_i
        return out

    @property
    def theta_i(self) -> float:
        """The slice's light elevation, degrees."""
        return self._theta_i

    @property
    def rmse(self) -> np.ndarray | None:
        """Per-channel RMSE of ``f`` (sr^-1) over the data's domain, ``None`` without data."""
        return None if self.samples is None else self._rmse

    @property
    def n_used(self) -> int:
        """The samples the RMSE is over."""
        return int(np.count_nonzero(self._used)) if self.samples is not None else 0

    def _data_arrays(self) -> None:
        s = self.samples
        if s is None:
            up = np.array([[0.0, 0.0, 1.0]])
            self._data = (up, up, np.zeros((1, len(self.channels))), np.zeros(1, bool))
            self._used = self._data[3]
            return
        wi, wo = np.asarray(s.wi, np.float64), np.asarray(s.wo, np.float64)
        cos_max = max(math.cos(math.radians(self.max_theta + 1e-9)), 0.0)
        low = np.minimum(wi[:, 2], wo[:, 2])
        used = (low >= cos_max) & (low > 0)
        if s.weight is not None:
            used &= np.asarray(s.weight, np.float64) > 0
        self._used = used
        self._data = (wi, wo, np.asarray(s.values, np.float64), used)

    # -- one frame ------------------------------------------------------------------------
    def compute(self):
        """``(x, f, image, rmse)``: the slice angles (degrees), ``f`` there ``(M, C)``, the
        sphere's linear radiance and the RMSE, from one compiled call (module docstring)."""
        x = self._x
        wi, wo = in_plane(self._theta_i, x)
        f, image, rmse = frame_arrays(
            self._base, self._values, wi, wo, *self._data, self.scene, self.size
        )
        f = np.asarray(f, np.float64)[: x.size]
        return x, f, np.asarray(image, np.float64), np.asarray(rmse, np.float64)

    def update(self, **values) -> Explorer:
        """Set sliders by label (``m=0.1``, ``**{"kd[r]": 0.3}``, ``theta_i=45``) and redraw."""
        new_theta = None
        for label, v in values.items():
            if label == "theta_i":
                new_theta = float(v)
                continue
            spec = next((s for s in self.specs if s.label == label), None)
            if spec is None:
                names = ", ".join([s.label for s in self.specs] + ["theta_i"])
                raise ValueError(f"explore: no slider {label!r}; the sliders are {names}.")
            if spec.index is None:
                self._values[spec.name] = np.asarray(float(v), np.float64)
            else:
                arr = self._values[spec.name].copy()
                arr[spec.index] = float(v)
                self._values[spec.name] = arr
        if new_theta is not None and new_theta != self._theta_i:
            if not 0.0 <= new_theta < 90.0:
                raise ValueError(f"explore: theta_i must lie in [0, 90) degrees, got {new_theta}.")
            self._theta_i = new_theta
            self._draw_views()
        else:
            self._redraw()
        self._sync_widgets()
        return self

    # -- drawing --------------------------------------------------------------------------
    def _title(self, rmse: bool = True) -> str:
        """The model's name, and the RMSE over the data where there are data."""
        name = self._base.name
        if self.samples is None or not rmse:
            return name if self.samples is None else f"{name} vs measured"
        rmse = "  ".join(f"{c} {v:.3g}" for c, v in zip(self.channels, self._rmse, strict=False))
        return f"{name}: RMSE {rmse} sr⁻¹ over {self.n_used} samples (θ ≤ {self.max_theta:g}°)"

    def _draw_views(self) -> None:
        """Draw every view from scratch (first frame, new theta_i)."""
        self._image = None
        fig = new_figure(FIGSIZE)
        fig.set_dpi(DPI)
        left, mid, right = fig.subfigures(1, 3, width_ratios=(1.2, 1.25, 0.75))
        sources = [self.model] + ([self.samples] if self.samples is not None else [])
        labels = [self._base.name] + (["measured"] if self.samples is not None else [])
        ti = self._theta_i
        kw = dict(theta_i=ti, channel=self.channel, labels=labels)
        slice(*sources, log=self.log, fig=left, title="in-plane slice", **kw)
        polar(*sources, fig=mid, title="polar lobe", **kw)
        data = left.plot_data
        self._slice_data = data
        self._x = data.panels[0].curves[0].x
        self._drawn = data.drawn
        self._slice_ax = left.axes[0]
        self._polar_ax = mid.axes[0]
        k = len(self._drawn)
        self._slice_lines = self._slice_ax.lines[:k]
        self._polar_lines = self._polar_ax.lines[:k]
        self._light_ray = self._polar_ax.lines[-1]
        self._points = [p.y[:, self._drawn] for p in data.panels[0].points]
        self._polar_points = [p.y[:, self._drawn] for p in mid.plot_data.panels[0].points]
        ax = right.subplots()
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"exact sphere, {self.size}²", fontsize=9)
        self._image_ax = ax
        self._image = None
        self._background = None
        self.figure = fig
        self._suptitle = fig.suptitle("")
        self._redraw(first=True)

    def _log_limits(self, f):
        """:func:`~brdffit.plot._slice.log_limits` of the slice with these values."""
        panel = self._slice_data.panels[0]
        panel.curves[0].y = f
        return log_limits(self._slice_data)

    def _limits(self, f, lobe):
        """The slice's value limits and the lobe's radius limit for these values."""
        drawn = self._drawn
        if self.log:
            lim = self._log_limits(f) or (1e-3, 1.0)
        else:
            top = max([_peak(f[:, drawn])] + [_peak(p) for p in self._points])
            lim = (0.0, max(top, 1e-12) * 1.05)
        rmax = max([_peak(lobe[:, drawn])] + [_peak(p) for p in self._polar_points])
        return lim, max(rmax, 1e-12) * 1.05

    def _limits_hold(self, lim, rmax) -> bool:
        """Whether the drawn axes still show these values well (else: a full redraw)."""
        (_, hi), (_, cur_hi) = lim, self._slice_ax.get_ylim()
        cur_r = self._polar_ax.get_rmax()
        shrink = 1000.0 if self.log else 4.0
        return cur_hi / shrink <= hi <= cur_hi and cur_r / 4.0 <= rmax <= cur_r

    def _redraw(self, first: bool = False) -> None:
        x, f, image, rmse = self.compute()
        self._rmse = rmse
        for line, ch in zip(self._slice_lines, self._drawn, strict=True):
            line.set_ydata(f[:, ch])
        lobe = f * np.cos(np.radians(x))[:, None]
        for line, ch in zip(self._polar_lines, self._drawn, strict=True):
            line.set_ydata(lobe[:, ch])
        if self._exposure is None:  # one exposure for every frame: brightness changes show
            lit = image[image.sum(-1) > 0]
            y = lit[:, :3] @ np.array([0.2126, 0.7152, 0.0722]) if lit.shape[-1] >= 3 else lit
            top = float(np.percentile(y, 99)) if y.size else 1.0
            self._exposure = math.log2(0.8 / max(top, 1e-12))
        rgb = image if image.shape[-1] == 3 else np.repeat(image[..., :1], 3, -1)
        srgb = to_srgb8(rgb, self._exposure)
        if self._image is None:
            self._image = self._image_ax.imshow(srgb, interpolation="nearest")
        else:
            self._image.set_data(srgb)
        # in the widget the RMSE is an HTML line (text is the slowest thing to redraw)
        self._suptitle.set_text(self._title(rmse=not self._live))
        lim, rmax = self._limits(f, lobe)
        if first or self._background is None or not self._limits_hold(lim, rmax):
            self._full_draw(lim, rmax, first)
        else:  # blit: the axes as drawn, then the artists a move changes
            canvas = self.figure.canvas
            canvas.restore_region(self._background)
            for artist in self._dynamic:
                self.figure.draw_artist(artist)
        if self._live:
            self._image_widget.value = self.jpeg()
            self._label.value = self._title()

    def _full_draw(self, lim, rmax, first: bool) -> None:
        """Draw everything: the axes at new limits, stored as the background of later moves.

        The limits leave headroom (a decade on a log axis, half the range on a linear
        one) so that a drag redraws the axes seldom.
        """
        lo, hi = lim
        self._slice_ax.set_ylim(lo, hi * (HEADROOM_LOG if self.log else HEADROOM))
        rmax = rmax * HEADROOM
        self._polar_ax.set_rlim(0.0, rmax)
        self._light_ray.set_ydata([0.0, rmax])
        canvas = self.figure.canvas
        for artist in self._dynamic:
            artist.set_animated(True)  # left out of the background
        canvas.draw()
        if first:  # keep the first layout: the constrained solver is most of a redraw
            self.figure.set_layout_engine("none")
        self._background = canvas.copy_from_bbox(self.figure.bbox)
        for artist in self._dynamic:
            self.figure.draw_artist(artist)
        self.full_draws += 1

    @property
    def _dynamic(self) -> list:
        text = [self._suptitle] if not self._live and self.samples is not None else []
        return [*self._slice_lines, *self._polar_lines, self._image, *text]

    def png(self) -> bytes:
        """The figure as drawn last, PNG bytes (the static figure)."""
        return self._encode("png", compress_level=1)

    def jpeg(self) -> bytes:
        """The figure as drawn last, JPEG bytes: what a move sends to the notebook (a PNG
        of the figure takes ten times longer to encode)."""
        return self._encode("jpeg", quality=JPEG_QUALITY)

    def _encode(self, fmt: str, **options) -> bytes:
        from PIL import Image

        canvas = self.figure.canvas
        w, h = canvas.get_width_height(physical=True)
        rgb = Image.frombuffer("RGBA", (w, h), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
        buf = io.BytesIO()
        rgb.convert("RGB").save(buf, format=fmt, **options)
        return buf.getvalue()

    # -- widgets --------------------------------------------------------------------------
    @property
    def widget(self):
        """The ipywidgets box: sliders, the RMSE line and the figure (needs ipywidgets)."""
        if self._widget is None:
            self._widget = self._build_widget()
        return self._widget

    def _build_widget(self):
        import ipywidgets as w

        style = {"description_width": "70px"}
        layout = w.Layout(width="300px")
        self._sliders = {}
        for s in self.specs:
            if s.scale == "log":
                lo, hi = math.log10(s.lo), math.log10(s.hi)
                slider = w.FloatLogSlider(
                    value=s.value,
                    base=10,
                    min=lo,
                    max=hi,
                    step=(hi - lo) / SLIDER_STEPS,
                    readout_format=".4g",
                )
            else:
                slider = w.FloatSlider(
                    value=s.value,
                    min=s.lo,
                    max=s.hi,
                    step=(s.hi - s.lo) / SLIDER_STEPS,
                    readout_format=".4g",
                )
            slider.description = s.label
            slider.tooltip = s.doc
            self._sliders[s.label] = slider
        self._sliders["theta_i"] = w.FloatSlider(
            value=self._theta_i, min=0.0, max=89.0, step=1.0, readout_format=".0f"
        )
        self._sliders["theta_i"].description = "θi (°)"
        for label, slider in self._sliders.items():
            slider.style = style
            slider.layout = layout
            slider.observe(self._on_slider(label), names="value")
        self._label = w.HTML(self._title())
        self._live = True  # the title without the RMSE from here on, drawn once
        self._suptitle.set_animated(False)
        self._background = None
        self._image_widget = w.Image(format="jpeg")
        self._redraw()
        grid = w.GridBox(
            list(self._sliders.values()),
            layout=w.Layout(grid_template_columns="repeat(3, 310px)"),
        )
        return w.VBox([grid, self._label, self._image_widget])

    def _on_slider(self, label: str):
        def callback(change):
            if not self._syncing:
                self.update(**{label: change["new"]})

        return callback

    def _sync_widgets(self) -> None:
        if not self._live:
            return
        self._syncing = True
        try:
            for label, v in self.values.items():
                if self._sliders[label].value != v:
                    self._sliders[label].value = v
        finally:
            self._syncing = False

    def _repr_mimebundle_(self, include=None, exclude=None):
        bundle = {
            "text/plain": repr(self),
            "image/png": base64.b64encode(self.png()).decode("ascii"),
        }
        try:
            view = self.widget._repr_mimebundle_(include=include, exclude=exclude)
        except ImportError:  # no ipywidgets: the static figure alone
            return bundle
        return {**bundle, **(view or {})}

    def __repr__(self) -> str:
        values = ", ".join(f"{k}={v:.4g}" for k, v in self.values.items())
        return f"Explorer({self._base.name}: {values})"


def explore(model_or_fit, data=None, **options) -> Explorer:
    """Sliders for every declared parameter of a model, and the views they move.

    Args:
        model_or_fit: a model (any :class:`~brdffit.AbstractBRDF`, a sum included), a
            :class:`~brdffit.FitResult`, a fit JSON's path or its dict.
        data: measured :class:`~brdffit.Samples` (read a file with :func:`brdffit.load`
            first): the points on the slice and the live RMSE.
        **options: ``theta_i`` (the slice's light elevation, degrees, default 30),
            ``size`` (the sphere's side in pixels, default 128), ``log`` (a log value
            axis on the slice, default ``True``), ``channel`` (``None`` for all, or a
            name), ``scene`` (the sphere's :class:`~brdffit.Scene`, default
            :func:`brdffit.default_scene`), ``max_theta`` (the RMSE's domain in degrees,
            default the fit's, else 80).

    Returns:
        An :class:`Explorer`: displayed in a notebook it shows
        the sliders and the figure (and a PNG of the figure where widgets do not render);
        ``.update(**values)`` sets sliders by label (``"m"``, ``"kd[g]"``, ``"theta_i"``),
        ``.model`` is the model at the sliders' values, ``.figure`` the matplotlib figure,
        ``.rmse`` the per-channel RMSE (sr^-1) or ``None`` without data.
    """
    return Explorer(model_or_fit, data, **options)


__all__ = ["Explorer", "SliderSpec", "explore", "frame_arrays", "slider_range", "slider_specs"]
