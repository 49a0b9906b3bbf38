"""`make docs` (docs/build_site.py): a notebook rendered to HTML that reads offline, with its figures embedded and its
equations typeset by the local MathJax. MathJax comes once from the npm registry; without npm or the registry the test
is skipped, saying so."""
import re, shutil, subprocess, sys
import pytest


def test_a_notebook_page_reads_offline(tmp_path, repo_root):
    if shutil.which('npm') is None: pytest.skip('npm is not installed: make docs fetches MathJax with npm pack')
    r = subprocess.run([sys.executable, str(repo_root / 'docs' / 'build_site.py'), '--out', str(tmp_path), '--only', '09_epipolar'],
                       capture_output=True, text=True, timeout=900)
    if r.returncode != 0 and 'npm pack' in r.stdout + r.stderr: pytest.skip(f'the npm registry is not reachable: {r.stderr[-300:]}')
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    page = (tmp_path / '09_epipolar.html').read_text()
    assert '<script src="mathjax/tex-mml-chtml.js"' in page and (tmp_path / 'mathjax' / 'tex-mml-chtml.js').is_file()
    assert "inlineMath: [['$', '$']" in page                          # the notebooks' $...$ is typeset by MathJax 3
    assert page.count('data:image/png;base64,') >= 1                  # its figures are in the page
    assert not re.search(r'''<(script|link|img|iframe|source)\b[^>]*\b(src|href)\s*=\s*["'](https?:)?//''', page)
    index = (tmp_path / 'index.html').read_text()
    assert 'href="09_epipolar.html"' in index and 'The two commands' in index    # the README is on the index page
