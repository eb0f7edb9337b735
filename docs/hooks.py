"""mkdocs hooks: pages generated from the code, so that the docs cannot drift from it.

- ``<!-- params NAME -->`` becomes model NAME's formula (the ``.. math::`` block of its class
  docstring, so a formula is written once) and the table of its declared parameters and
  static options (:meth:`brdffit.AbstractBRDF.declared`, the dataclass fields marked static);
- ``<!-- cli -->`` becomes ``brdffit --help`` and every ``brdffit COMMAND --help``, from the
  parser the command line itself builds (:func:`brdffit.cli.build_parser`);
- the notebooks in ``notebooks/`` are added to the site as ``notebooks/NAME.ipynb`` before
  mkdocs-jupyter converts them, so they are rendered from their committed sources; the
  nav's "Notebooks" section lists every one of them after its index page, and
  ``<!-- notebooks -->`` becomes a list of them with their titles, so that a notebook
  added to ``notebooks/`` needs no edit here;
- each ``benchmarks/results/NAME.md`` becomes the page ``benchmarks/NAME.md``, which
  includes the file itself (``pymdownx.snippets``: no number is copied), listed in the
  nav's "Benchmarks" section after its index, and ``<!-- benchmarks -->`` becomes the
  list of them with their titles.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import os
import pathlib
import re

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

ROOT = pathlib.Path(__file__).resolve().parent.parent
_PARAMS = re.compile(r"<!-- params ([a-z0-9-]+) -->")
_CLI = "<!-- cli -->"
_NOTEBOOKS = "<!-- notebooks -->"


def _notebooks() -> list[pathlib.Path]:
    return sorted((ROOT / "notebooks").glob("*.ipynb"))


_BENCHMARKS = "<!-- benchmarks -->"


def _results() -> list[pathlib.Path]:
    return sorted((ROOT / "benchmarks" / "results").glob("*.md"))


def on_config(config):
    for entry in config["nav"] or []:
        if isinstance(entry, dict) and "Notebooks" in entry:
            pages = [p for p in entry["Notebooks"] if not str(p).endswith(".ipynb")]
            entry["Notebooks"] = pages + [f"notebooks/{p.name}" for p in _notebooks()]
        if isinstance(entry, dict) and "Benchmarks" in entry:
            entry["Benchmarks"] = list(entry["Benchmarks"]) + [
                f"benchmarks/{p.name}" for p in _results()
            ]
    return config


@event_priority(100)  # before mkdocs-jupyter's on_files picks the notebooks up
def on_files(files, config):
    for path in _notebooks():
        uri = f"notebooks/{path.name}"
        if files.get_file_from_path(uri) is None:
            files.append(
                File(uri, str(ROOT), config["site_dir"], config["use_directory_urls"])
            )
    for path in _results():
        uri = f"benchmarks/{path.name}"
        if files.get_file_from_path(uri) is None:
            snippet = f'--8<-- "benchmarks/results/{path.name}"\n'
            files.append(File.generated(config, uri, content=snippet))
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.png")):
        uri = f"benchmarks/{path.name}"  # beside its page, for an image a result file shows
        if files.get_file_from_path(uri) is None:
            files.append(File.generated(config, uri, abs_src_path=str(path)))
    return files


def on_page_markdown(markdown, page, config, files):
    if "<!-- params " in markdown:
        markdown = _PARAMS.sub(lambda m: _params_table(m.group(1)), markdown)
    if _CLI in markdown:
        markdown = markdown.replace(_CLI, _cli_reference())
    if _NOTEBOOKS in markdown:
        markdown = markdown.replace(_NOTEBOOKS, _notebook_list())
    if _BENCHMARKS in markdown:
        markdown = markdown.replace(_BENCHMARKS, _benchmark_list())
    return markdown


def _benchmark_list() -> str:
    """``| [title](NAME.md) | `benchmarks/results/NAME.md` |`` for each result file."""
    rows = ["| page | file |", "|---|---|"]
    for path in _results():
        head = path.read_text().lstrip().partition("\n")[0]
        title = head.lstrip("# ").strip() if head.startswith("#") else path.stem
        rows.append(f"| [{title}]({path.name}) | `benchmarks/results/{path.name}` |")
    return "\n".join(rows)


def _notebook_list() -> str:
    """``- [title](NAME.ipynb): first sentence`` for each notebook, from its first cell."""
    lines = []
    for path in _notebooks():
        cells = json.loads(path.read_text())["cells"]
        text = "".join(cells[0]["source"]) if cells and cells[0]["cell_type"] == "markdown" else ""
        head, _, rest = text.partition("\n")
        title = head.lstrip("# ").strip() if head.startswith("#") else path.stem
        paragraph = rest.strip().split("\n\n")[0]
        first = " ".join(paragraph.split()).split(". ")[0].rstrip(".:")
        lines.append(f"- [{title}]({path.name})" + (f": {first}." if first else ""))
    return "\n".join(lines)


def _params_table(name: str) -> str:
    import brdffit

    cls = brdffit.model_class(name)
    rows = [f"[`brdffit.{cls.__name__}`][brdffit.{cls.__name__}], registered as `{name}`:", ""]
    math = _math(inspect.getdoc(cls) or "")
    if math:
        rows += ["$$", math, "$$", ""]
    rows += [
        "| parameter | layout | default | model accepts | fit range | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for p in cls.declared():
        layout = "per channel" if p.per_channel else "shared"
        if not p.per_channel and p.may_be_per_channel:
            layout += " (or per channel)"
        rows.append(
            f"| `{p.name}` | {layout} | {p.default:g} | {p.describe_domain()} | "
            f"{p.constraint.describe()} | {p.doc} |"
        )
    options = [f for f in dataclasses.fields(cls) if f.metadata.get("static")]
    if options:
        rows += ["", "| option | default |", "|---|---|"]
        rows += [f"| `{f.name}` | `{f.default!r}` |" for f in options]
    return "\n".join(rows)


def _cli_reference() -> str:
    os.environ["COLUMNS"] = "100"  # argparse wraps the help at this width
    from brdffit.cli import build_parser

    parser = build_parser()
    parser.prog = "brdffit"
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parts = ["## `brdffit`", "", "```text", parser.format_help().rstrip(), "```", ""]
    for name, p in sub.choices.items():
        parts += [f"## `brdffit {name}`", "", "```text", p.format_help().rstrip(), "```", ""]
    return "\n".join(parts)


def _math(doc: str) -> str:
    """The body of the first ``.. math::`` block of a docstring, dedented."""
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        if line.strip().startswith(".. math::"):
            body = [line.split("::", 1)[1].strip()]
            for nxt in lines[i + 1 :]:
                if nxt.strip() and not nxt.startswith(" "):
                    break
                body.append(nxt.strip())
            return "\n".join(b for b in body if b).strip()
    return ""
