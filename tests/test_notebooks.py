"""Every notebook in notebooks/ executes without error (nbclient, a python3 kernel), and
every committed notebook is stripped of outputs.

The kernel is this interpreter's ipykernel: a kernelspec written into a
temporary JUPYTER_PATH, so a user-level "python3" kernelspec elsewhere on the
machine cannot redirect the run to another environment.

Stripped: no code cell holds outputs or an execution count, and the notebook's
metadata holds no widget state (what nbstripout removes), so that a diff shows code.
"""

from __future__ import annotations

import pathlib

import pytest

NOTEBOOK_DIR = pathlib.Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
KERNEL_NAME = "brdffit-test-python3"
CELL_TIMEOUT_S = 120


@pytest.fixture(scope="module")
def kernel_path(tmp_path_factory):
    from ipykernel.kernelspec import write_kernel_spec

    root = tmp_path_factory.mktemp("jupyter")
    write_kernel_spec(path=str(root / "kernels" / KERNEL_NAME))  # argv[0] = sys.executable
    return root


# With no notebooks the single None case fails (an empty parameter set would skip).
@pytest.mark.parametrize(
    "path", NOTEBOOKS or [None], ids=[p.name for p in NOTEBOOKS] or ["no-notebooks"]
)
def test_notebook_executes(path, kernel_path, monkeypatch):
    assert path is not None, f"no notebooks found in {NOTEBOOK_DIR}"
    import nbformat
    from nbclient import NotebookClient

    monkeypatch.setenv("JUPYTER_PATH", str(kernel_path))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name=KERNEL_NAME,
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
    )
    client.execute()  # raises CellExecutionError on the first failing cell
    n_code = sum(c.cell_type == "code" for c in nb.cells)
    assert n_code > 0, f"{path.name} has no code cells"
    # headless, the explorer still shows its figure: a PNG beside the widget's view
    for cell in nb.cells:
        if cell.cell_type == "code" and "explore(" in cell.source:
            kinds = {k for out in cell.outputs for k in out.get("data", {})}
            assert "image/png" in kinds, f"{path.name}: the explorer cell shows no PNG"


@pytest.mark.parametrize(
    "path", NOTEBOOKS or [None], ids=[p.name for p in NOTEBOOKS] or ["no-notebooks"]
)
def test_notebook_is_stripped(path):
    assert path is not None, f"no notebooks found in {NOTEBOOK_DIR}"
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        assert cell.outputs == [], f"{path.name}: cell {k} has outputs (strip them)"
        assert cell.execution_count is None, f"{path.name}: cell {k} has an execution count"
    assert "widgets" not in nb.metadata, f"{path.name}: widget state in the metadata"
