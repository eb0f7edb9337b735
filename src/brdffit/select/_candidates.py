"""Candidates of a model selection: a registered model name with its options, and a label.

A candidate is a name (``"ggx"``, ``"lambert+ggx+ggx"``) or a ``(name, options)`` pair.
The options are the model's static options (``{"fresnel": "schlick"}``) and any of the
fit's per-model settings in :data:`FIT_OPTIONS` (``{"per_channel": ("eta",)}``). On the
command line the same is ``name:key=value:key=value`` (``cook-torrance:fresnel=schlick``,
``cook-torrance:per_channel=eta``); the label, ``name[key=value,...]``, is read back too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .._registry import model_class

__all__ = ["Candidate", "DEFAULT_CANDIDATES", "FIT_OPTIONS", "candidate", "parse_candidates"]

#: Options that go to :func:`brdffit.fit` rather than to the model's constructor.
FIT_OPTIONS = frozenset({"per_channel", "fixed", "init", "bounds", "multistart", "max_steps"})

#: The default ladder, cheapest to richest: diffuse only (Lambert, then Oren-Nayar), an
#: empirical lobe (Blinn-Phong), Cook-Torrance with Schlick's F and one eta, with the
#: full dielectric F, with one eta per channel, GGX-Smith as a dielectric and as a
#: conductor, ABC, and two GGX lobes over a Lambertian base.
DEFAULT_CANDIDATES = (
    "lambert",
    "oren-nayar",
    "blinn-phong",
    ("cook-torrance", {"fresnel": "schlick"}),
    "cook-torrance",
    ("cook-torrance", {"per_channel": ("eta",)}),
    "ggx",
    "ggx-conductor",
    "abc",
    "lambert+ggx+ggx",
)


@dataclass(frozen=True)
class Candidate:
    """One model to try: ``name`` (the registry's), model options and fit options."""

    name: str
    model_options: dict = field(default_factory=dict)
    fit_options: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        """``name`` or ``name[key=value,...]``, unique within a ladder."""
        opts = {**self.model_options, **self.fit_options}
        if not opts:
            return self.name
        cells = []
        for k, v in sorted(opts.items()):
            if isinstance(v, list | tuple):
                v = "+".join(str(x) for x in v)
            cells.append(f"{k}={v}")
        return f"{self.name}[{','.join(cells)}]"

    def options(self) -> dict:
        """Model and fit options together, JSON-ready."""
        out = {}
        for k, v in {**self.model_options, **self.fit_options}.items():
            out[k] = list(v) if isinstance(v, tuple) else v
        return out


def _value(key: str, text: str):
    if key == "per_channel" or key == "fixed":
        return tuple(x for x in text.replace("+", " ").split() if x)
    if key in ("multistart", "max_steps"):
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"candidate option {key}={text!r}: must be an integer.") from None
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text)
    except ValueError:
        return text


def candidate(spec) -> Candidate:
    """The :class:`Candidate` of a name, a ``(name, options)`` pair, a Candidate, or a
    command-line string (``name:key=value``) or label (``name[key=value,...]``).

    Raises:
        ValueError: an unknown model name (with the known ones) or a malformed option.
    """
    if isinstance(spec, Candidate):
        model_class(spec.name)
        return spec
    options: dict = {}
    if isinstance(spec, tuple | list) and len(spec) == 2 and isinstance(spec[0], str):
        name, given = spec
        if not isinstance(given, dict):
            raise ValueError(f"candidate {spec!r}: the options must be a dict.")
        options = dict(given)
    elif isinstance(spec, str):
        text = spec.strip()
        if text.endswith("]") and "[" in text:
            name, rest = text[:-1].split("[", 1)
            parts = [p for p in rest.split(",") if p]
        else:
            name, *parts = text.split(":")
        for part in parts:
            if "=" not in part:
                raise ValueError(f"candidate {spec!r}: option {part!r} must be key=value.")
            k, v = part.split("=", 1)
            options[k.strip()] = _value(k.strip(), v.strip())
    else:
        raise ValueError(
            f"a candidate must be a model name or a (name, options) pair, got {spec!r}."
        )
    name = name.strip()
    if not name:
        raise ValueError(f"candidate {spec!r}: no model name.")
    model_class(name)  # unknown names fail here, with the known ones
    for k in ("per_channel", "fixed"):
        if isinstance(options.get(k), str):
            options[k] = (options[k],)
    fit_opts = {k: v for k, v in options.items() if k in FIT_OPTIONS}
    model_opts = {k: v for k, v in options.items() if k not in FIT_OPTIONS}
    return Candidate(name, model_opts, fit_opts)


def _split(text: str) -> list[str]:
    """``text`` split at the commas outside ``[...]``."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    return parts + [cur]


def parse_candidates(specs) -> tuple[Candidate, ...]:
    """Candidates of ``specs`` (None: :data:`DEFAULT_CANDIDATES`; a string: comma-separated).

    Raises:
        ValueError: an empty list, an unknown name, or two candidates with one label.
    """
    if specs is None:
        specs = DEFAULT_CANDIDATES
    if isinstance(specs, str):
        specs = [s for s in (p.strip() for p in _split(specs)) if s]
    specs = list(specs)
    if not specs:
        raise ValueError("the candidate list is empty; name at least one model.")
    out = tuple(candidate(s) for s in specs)
    labels = [c.label for c in out]
    for lab in labels:
        if labels.count(lab) > 1:
            raise ValueError(f"candidate {lab!r} is listed twice.")
    return out
