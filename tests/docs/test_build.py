"""The documentation builds with warnings as errors, and its key pages are there.

The build runs the gallery (real folds, about half a minute) and imports every module of
the API reference, so a docstring that numpydoc cannot parse, a broken cross-reference
or an example that fails breaks this test. The sources are copied to a temporary
folder first: sphinx-gallery and autosummary write generated sources next to
``conf.py``, and the test leaves the work tree as it was.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
GENERATED = ("_build", "auto_examples", "api/generated", "sg_execution_times.rst")

pytest.importorskip("sphinx", reason="the documentation tools are not installed (pip install -e '.[docs]')")
for _module in ("pydata_sphinx_theme", "numpydoc", "sphinx_gallery"):
    pytest.importorskip(_module, reason=f"{_module} is not installed (pip install -e '.[docs]')")


@pytest.fixture(scope="module")
def built_site(tmp_path_factory):
    """Build the site once with ``-W --keep-going``; yield ``(html folder, build log)``."""
    base = tmp_path_factory.mktemp("docs")
    source = base / "source"
    shutil.copytree(DOCS, source, ignore=lambda folder, names: [
        n for n in names if str((Path(folder) / n).relative_to(DOCS)) in GENERATED])
    html = base / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                           str(source), str(html)], capture_output=True, text=True, cwd=base,
                          env={**os.environ, "MPLBACKEND": "Agg"}, timeout=900)
    assert proc.returncode == 0, f"sphinx-build -W failed ({proc.returncode}):\n{proc.stderr[-6000:]}"
    yield html, proc.stderr


@pytest.mark.slow
def test_build_has_no_warnings(built_site):
    _, log = built_site
    assert "WARNING" not in log and "ERROR" not in log, log[-4000:]


@pytest.mark.slow
@pytest.mark.parametrize("page", [
    "index.html", "install.html", "quickstart.html",
    "theory/index.html", "theory/conventions.html", "theory/models.html", "theory/quantities.html",
    "theory/source_study.html",
    "howto/index.html", "howto/fold.html", "howto/states.html", "howto/study.html", "howto/sweep.html",
    "howto/fe.html", "howto/serve.html", "figure_style.html",
    "api/index.html", "api/modules.html",
])
def test_key_pages_exist(built_site, page):
    html, _ = built_site
    path = html / page
    assert path.is_file(), f"{page} was not built"
    assert "<h1>" in path.read_text(), f"{page} has no title"


@pytest.mark.slow
def test_api_page_of_fold_documents_the_function(built_site):
    html, _ = built_site
    text = (html / "api" / "generated" / "ringfold.fold.html").read_text()
    # the function's signature and its numpydoc sections
    assert 'id="ringfold.fold"' in text
    for section in ("Parameters", "Returns", "Raises"):
        assert section in text, f"the fold page has no {section} section"
    # every top-level export has its page
    import ringfold

    missing = [name for name in ringfold.__all__ if not name.startswith("__") and name != "MODELS"
               and not (html / "api" / "generated" / f"ringfold.{name}.html").is_file()]
    assert not missing, f"top-level exports without an API page: {missing}"


@pytest.mark.slow
def test_gallery_has_every_example_with_figures(built_site):
    html, _ = built_site
    index = (html / "auto_examples" / "index.html").read_text()
    scripts = sorted(p.stem for p in (DOCS / "examples").glob("plot_*.py"))
    assert len(scripts) >= 5
    for name in scripts:
        assert f"{name}.html" in index, f"the gallery index does not list {name}"
        page = (html / "auto_examples" / f"{name}.html").read_text()
        images = re.findall(r'src="(\.\./_images/sphx_glr_' + name + r'_\d+\.png)"', page)
        assert images, f"{name} shows no figure"
        for src in images:
            image = (html / "auto_examples" / src).resolve()
            assert image.is_file() and image.stat().st_size > 5000, f"{src} of {name} is missing or empty"
    thumbnails = list((html / "_images").glob("sphx_glr_plot_*_thumb.png"))
    assert len(thumbnails) == len(scripts)


@pytest.mark.slow
def test_gallery_prints_computed_values(built_site):
    """The examples' printed output is on their pages: the concave hexagon's packing and the circle's 1/9."""
    html, _ = built_site
    hexagon = (html / "auto_examples" / "plot_concave_hexagon.html").read_text()
    assert re.search(r"folded: 3 loops, straight sides: True, packing ratio \d+\.\d\d %", hexagon)
    circle = (html / "auto_examples" / "plot_circle_three_loops.html").read_text()
    m = re.search(r"packing ratio = (0\.\d+), 1/9 = 0\.11111", circle)
    assert m and abs(float(m.group(1)) - 1 / 9) < 1e-3  # the circle's exact packing ratio (rod mesh error ~1e-5)


@pytest.mark.slow
def test_figure_style_page_shows_every_before_image_beside_one_drawn_by_the_build(built_site):
    html, _ = built_site
    page = (html / "figure_style.html").read_text()
    before = sorted((DOCS / "_static" / "figures" / "before").glob("fold-*.png")) + \
        sorted((DOCS / "_static" / "figures" / "before").glob("study-hexagon-[!a]*.png"))
    for image in before:
        assert image.name in page, f"{image.name} is not shown"
    drawn = sorted((html / "_images").glob("sphx_glr_plot_figure_style_0*.png"))
    assert len(drawn) == len(before) and all(p.name in page for p in drawn)
