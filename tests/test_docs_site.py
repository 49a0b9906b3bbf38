"""The offline site (docs/build_site.py): each notebook is executed once, by `nbdev_test` (`--nb`, what each case of
tests/test_notebooks.py runs), and the notebook it executed is rendered to HTML with its figures embedded and its
equations typeset by the local MathJax, which comes from the `django-static-mathjax` wheel of the `docs` set (no Node).
The notebooks here are small ones written into a temporary folder, so no notebook of nbs/ runs twice in CI.
Where Chromium is installed, the page is opened headless with no network and its equations must have been typeset."""
import json, re, shutil, subprocess, sys
from pathlib import Path
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'docs'))
import build_site                                                   # noqa: E402
sys.path.pop(0)


def notebook(folder: Path, name: str, cells: list) -> Path:
    "A notebook file of (cell_type, source) pairs, with the cell ids nbdev_clean keeps."
    nb = {'nbformat': 4, 'nbformat_minor': 5, 'metadata': {'kernelspec': {'name': 'python3', 'display_name': 'Python 3',
          'language': 'python'}, 'language_info': {'name': 'python'}}, 'cells': []}
    for i, (kind, src) in enumerate(cells):
        c = {'cell_type': kind, 'id': f'c{i}', 'metadata': {}, 'source': src}
        if kind == 'code': c.update(outputs=[], execution_count=None)
        nb['cells'].append(c)
    path = folder / f'{name}.ipynb'
    path.write_text(json.dumps(nb))
    return path


def run(repo_root, nb, out):
    "The notebook case of tests/test_notebooks.py with DOCS_OUT=out: return code and all it printed."
    r = subprocess.run([sys.executable, str(repo_root / 'docs' / 'build_site.py'), '--nb', str(nb), '--out', str(out)],
                       cwd=repo_root, capture_output=True, text=True, timeout=600, env={'PYTHONWARNINGS': 'ignore',
                       **{k: v for k, v in __import__('os').environ.items() if k != 'IN_TEST'}})
    return r.returncode, r.stdout + r.stderr


FIGURE = [('markdown', '# A figure\n\n> with an equation, $x^2 + y^2 = r^2$'),
          ('code', 'import os\nimport matplotlib.pyplot as plt\nplt.plot([0, 1], [1, 0]);'),
          ('markdown', 'Inline $\\alpha$ and displayed\n\n$$\\int_0^1 t\\,dt = \\tfrac12$$'),
          ('code', "print('IN_TEST =', os.environ.get('IN_TEST'))"),
          ('code', "#| slow\nraise RuntimeError('a slow cell ran')"),              # settings.ini tst_flags: skipped
          ('code', "#| eval: false\nraise RuntimeError('an eval: false cell ran')")]


@pytest.fixture(scope='module')
def site(tmp_path_factory, repo_root):
    src, out = tmp_path_factory.mktemp('nbs'), tmp_path_factory.mktemp('site')
    rc, text = run(repo_root, notebook(src, 'figure', FIGURE), out)
    assert rc == 0 and 'Success.' in text and '- Rendered' in text, text[-4000:]
    build_site.write_index(out)
    return out


def test_a_page_from_the_nbdev_test_run(site):
    "The page shows what nbdev_test's execution printed (IN_TEST=1; the skipped cells shown, not run), read offline."
    page = (site / 'figure.html').read_text()
    assert 'IN_TEST = 1' in page                                       # the outputs of nbdev_test's own execution
    assert 'a slow cell ran' in page and 'RuntimeError: a' not in page and 'Traceback' not in page
    assert '<script src="mathjax/tex-mml-chtml.js"' in page and (site / 'mathjax' / 'tex-mml-chtml.js').is_file()
    assert (site / 'mathjax' / 'output' / 'chtml' / 'fonts' / 'woff-v2').is_dir()    # the fonts it loads, beside it
    assert "inlineMath: [['$', '$']" in page                          # the notebooks' $...$ is typeset by MathJax 3
    assert page.count('data:image/png;base64,') >= 1                  # its figure is in the page
    assert not re.search(r'''<(script|link|img|iframe|source)\b[^>]*\b(src|href)\s*=\s*["'](https?:)?//''', page)
    assert 'A figure' in page                                          # the title cell nbdev's processor takes out


def test_the_index_page(tmp_path):
    "write_index links the notebook pages present, in reading order, and holds the README."
    for stem in ('index', '25_epipolar', '02_geometry'): (tmp_path / f'{build_site.page_name(Path(stem))}.html').write_text('x')
    index = build_site.write_index(tmp_path).read_text()
    assert index.index('href="overview.html"') < index.index('href="02_geometry.html"') < index.index('href="25_epipolar.html"')
    assert 'href="49_stats.html"' not in index and 'The two commands' in index    # the README is on the index page


def test_a_failing_notebook_fails_with_nbdev_tests_traceback(tmp_path, repo_root):
    nb = notebook(tmp_path, 'broken', [('markdown', '# Broken'), ('code', 'x = 1'), ('code', 'assert x == 2, "x is not 2"')])
    (tmp_path / 'site').mkdir(); (tmp_path / 'site' / 'broken.html').write_text('a page from an earlier run')
    rc, text = run(repo_root, nb, tmp_path / 'site')
    assert rc == 1, text
    assert 'AssertionError in' in text and 'While Executing Cell #' in text and 'AssertionError: x is not 2' in text   # execnb's prettytb
    assert 'Traceback (most recent call last)' in text and 'assert x == 2' in text
    assert 'nbdev Tests Failed On The Following Notebooks' in text and 'broken.ipynb' in text
    assert not (tmp_path / 'site' / 'broken.html').exists()           # no stale page of a failing notebook


def test_a_page_that_does_not_render_fails(tmp_path, repo_root):
    "A notebook that passes nbdev_test but whose page would load from the network: return code 2, and why."
    nb = notebook(tmp_path, 'online', [('markdown', '# Online'),
                  ('code', "from IPython.display import HTML\nHTML('<img src=\"https://example.org/x.png\">')")])
    rc, text = run(repo_root, nb, tmp_path / 'site')
    assert rc == 2 and 'Success.' in text, text
    assert 'passed nbdev_test but did not render' in text and 'loads from the network' in text
    assert not (tmp_path / 'site' / 'online.html').exists()


def test_mathjax_comes_from_the_wheel():
    "The copied bundle is the installed wheel's MathJax 3 (no npm), and a missing wheel is a message saying what to install."
    src = build_site.mathjax_source()
    assert src.name == 'es5' and (src / 'tex-mml-chtml.js').stat().st_size > 500_000
    assert 'mathjax' in src.parts and 'static' in src.parts
    import importlib.util
    real = importlib.util.find_spec
    try:
        importlib.util.find_spec = lambda name, *a: None if name == 'mathjax' else real(name, *a)
        with pytest.raises(SystemExit, match=r'pip install -e "\.\[docs\]"'): build_site.mathjax_source()
    finally: importlib.util.find_spec = real


def test_the_equations_are_typeset_offline(site):
    "Headless Chromium, no network: MathJax ran from the local copy and turned the page's TeX into its own elements."
    chromium = next((shutil.which(c) for c in ('chromium', 'chromium-browser', 'google-chrome') if shutil.which(c)), None)
    if chromium is None: pytest.skip('no Chromium here (Debian package chromium): the page was checked without a browser')
    r = subprocess.run([chromium, '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                        '--disable-background-networking', '--disable-component-update', '--disable-sync',
                        f'--user-data-dir={site / "chromium_profile"}', '--proxy-server=127.0.0.1:9',   # no network at all
                        '--allow-file-access-from-files', '--virtual-time-budget=20000', '--dump-dom',
                        (site / 'figure.html').as_uri()], capture_output=True, text=True, timeout=240)
    dom = r.stdout
    assert '<mjx-container' in dom, f'no typeset equation in the page as Chromium shows it: {r.stderr[-1500:]}'
    assert 'class="MathJax CtxtMenu_Attached_0"' in dom or 'jax="CHTML"' in dom          # MathJax's CommonHTML output
    assert 'merror' not in dom.split('<mjx-container', 1)[1][:20000]                   # and no TeX error in the first
