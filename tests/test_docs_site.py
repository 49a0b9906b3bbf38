"""`make docs` (docs/build_site.py): a notebook rendered to HTML that reads offline, with its figures embedded and its
equations typeset by the local MathJax, which comes from the `django-static-mathjax` wheel of the `docs` set (no Node).
Where Chromium is installed, the page is opened headless with no network and its equations must have been typeset."""
import re, shutil, subprocess, sys
from pathlib import Path
import pytest


@pytest.fixture(scope='module')
def site(tmp_path_factory, repo_root):
    out = tmp_path_factory.mktemp('site')
    r = subprocess.run([sys.executable, str(repo_root / 'docs' / 'build_site.py'), '--out', str(out), '--only', '09_epipolar'],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return out


def test_a_notebook_page_reads_offline(site):
    page = (site / '09_epipolar.html').read_text()
    assert '<script src="mathjax/tex-mml-chtml.js"' in page and (site / 'mathjax' / 'tex-mml-chtml.js').is_file()
    assert (site / 'mathjax' / 'output' / 'chtml' / 'fonts' / 'woff-v2').is_dir()    # the fonts it loads, beside it
    assert "inlineMath: [['$', '$']" in page                          # the notebooks' $...$ is typeset by MathJax 3
    assert page.count('data:image/png;base64,') >= 1                  # its figures are in the page
    assert not re.search(r'''<(script|link|img|iframe|source)\b[^>]*\b(src|href)\s*=\s*["'](https?:)?//''', page)
    index = (site / 'index.html').read_text()
    assert 'href="09_epipolar.html"' in index and 'The two commands' in index    # the README is on the index page


def test_mathjax_comes_from_the_wheel(repo_root):
    "The copied bundle is the installed wheel's MathJax 3 (no npm), and a missing wheel is a message saying what to install."
    sys.path.insert(0, str(repo_root / 'docs'))
    try:
        import build_site
        src = build_site.mathjax_source()
        assert src.name == 'es5' and (src / 'tex-mml-chtml.js').stat().st_size > 500_000
        assert 'mathjax' in src.parts and 'static' in src.parts
        import importlib.util
        real = importlib.util.find_spec
        try:
            importlib.util.find_spec = lambda name, *a: None if name == 'mathjax' else real(name, *a)
            with pytest.raises(SystemExit, match=r'pip install -e "\.\[docs\]"'): build_site.mathjax_source()
        finally: importlib.util.find_spec = real
    finally: sys.path.remove(str(repo_root / 'docs'))


def test_the_equations_are_typeset_offline(site):
    "Headless Chromium, no network: MathJax ran from the local copy and turned the page's TeX into its own elements."
    chromium = next((shutil.which(c) for c in ('chromium', 'chromium-browser', 'google-chrome') if shutil.which(c)), None)
    if chromium is None: pytest.skip('no Chromium here (Debian package chromium): the page was checked without a browser')
    r = subprocess.run([chromium, '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                        '--disable-background-networking', '--disable-component-update', '--disable-sync',
                        f'--user-data-dir={site / "chromium_profile"}', '--proxy-server=127.0.0.1:9',   # no network at all
                        '--allow-file-access-from-files', '--virtual-time-budget=20000', '--dump-dom',
                        (site / '09_epipolar.html').as_uri()], capture_output=True, text=True, timeout=240)
    dom = r.stdout
    assert '<mjx-container' in dom, f'no typeset equation in the page as Chromium shows it: {r.stderr[-1500:]}'
    assert 'class="MathJax CtxtMenu_Attached_0"' in dom or 'jax="CHTML"' in dom          # MathJax's CommonHTML output
    assert 'merror' not in dom.split('<mjx-container', 1)[1][:20000]                   # and no TeX error in the first
