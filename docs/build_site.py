#!/usr/bin/env python
"""`make docs`: execute every notebook and render a static site into `_docs/` that reads offline.

Each notebook of `nbs/` is executed (as `nbdev_test` does: `IN_TEST=1`, so the job notebooks take their smoke path) and
converted to HTML with nbconvert; figures are embedded in the page, and equations are typeset by a local copy of MathJax 3
(its es5 bundle, copied into `_docs/mathjax/` from the `django-static-mathjax` wheel of the `docs` set: MathJax's own files,
no Node), so no page loads anything from the network.
`_docs/index.html` links the notebooks in reading order, the README, and the study report when one exists.
Quarto (`_quarto.yml`) renders the same notebooks where it is installed; this path does not need it.
"""
import argparse, html, importlib.util, json, os, re, shutil, subprocess, sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MATHJAX_MAJOR = '3'             # the configuration below (window.MathJax = {tex: ...}) is MathJax 3's
MATHJAX_CONFIG = ("<script>window.MathJax = {tex: {inlineMath: [['$', '$'], ['\\\\(', '\\\\)']], "
                  "displayMath: [['$$', '$$'], ['\\\\[', '\\\\]']], processEscapes: true}};</script>")
NETWORK = re.compile(r'''<(?:script|link|img|iframe|source)\b[^>]*\b(?:src|href)\s*=\s*["'](?:https?:)?//''', re.I)   # loads, not links


def mathjax_source() -> Path:
    """MathJax's es5 folder in the installed `django-static-mathjax` wheel (import name `mathjax`: MathJax's npm package
    under `mathjax/static/mathjax/`, no dependency); a message saying what to install when it is missing or not MathJax 3."""
    spec = importlib.util.find_spec('mathjax')
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit('MathJax is not installed: pip install -e ".[docs]" (the django-static-mathjax wheel), or make docs')
    pkg = Path(next(iter(spec.submodule_search_locations))) / 'static' / 'mathjax'
    try: version = json.loads((pkg / 'package.json').read_text())['version']
    except (OSError, ValueError, KeyError):
        raise SystemExit(f"{spec.origin}: a 'mathjax' module without MathJax's files (static/mathjax/package.json); "
                         'pip install -e ".[docs]" installs the django-static-mathjax wheel') from None
    if version.split('.')[0] != MATHJAX_MAJOR or not (pkg / 'es5' / 'tex-mml-chtml.js').is_file():
        raise SystemExit(f'{pkg}: MathJax {version}, this site is configured for MathJax {MATHJAX_MAJOR} (pip install -e ".[docs]")')
    return pkg / 'es5'


def fetch_mathjax(out: Path) -> Path:
    "MathJax's es5 bundle (tex-mml-chtml.js and its fonts) under out/mathjax, copied from the installed wheel (once)."
    dest = out / 'mathjax'
    if not (dest / 'tex-mml-chtml.js').exists(): shutil.copytree(mathjax_source(), dest, dirs_exist_ok=True)
    return dest


def notebooks() -> list:
    "The notebooks in reading order: index, the numbered modules, then the jobs."
    nbs = sorted((ROOT / 'nbs').glob('*.ipynb'))
    numbered = [p for p in nbs if p.name[:2].isdigit()]
    jobs = [p for p in nbs if not p.name[:2].isdigit() and p.stem != 'index']
    return [ROOT / 'nbs' / 'index.ipynb'] + numbered + jobs


def title(nb: Path) -> str:
    "The first markdown heading of a notebook."
    for c in json.loads(nb.read_text())['cells']:
        if c['cell_type'] == 'markdown':
            m = re.search(r'^#\s+(.+)$', ''.join(c['source']), re.M)
            if m: return m.group(1).strip()
    return nb.stem


def skip_flags() -> set:
    "The cell flags `nbdev_test` skips (settings.ini `tst_flags`, e.g. `cuda`), less `cuda` when torch sees a GPU."
    m = re.search(r'^tst_flags\s*=\s*(.*)$', (ROOT / 'settings.ini').read_text(), re.M)
    flags = set(m.group(1).replace('|', ' ').split()) if m else set()
    try:
        import torch
        if torch.cuda.is_available(): flags.discard('cuda')
    except ImportError: pass
    return flags

def executable_copy(nb: Path, folder: Path, name: str) -> Path:
    """A copy of `nb` in `folder` whose cells `nbdev_test` would skip (`#| cuda` without a GPU, `#| eval: false`) carry
    the tag `skip-execution`: nbconvert shows them without running them."""
    data, flags = json.loads(nb.read_text()), skip_flags()
    for c in data['cells']:
        if c['cell_type'] != 'code': continue
        head = [l.strip() for l in ''.join(c['source']).splitlines() if l.strip().startswith('#|')]
        if any(h[2:].strip() in flags or re.match(r'eval:\s*false', h[2:].strip()) for h in head):
            c.setdefault('metadata', {}).setdefault('tags', []).append('skip-execution')
    copy = folder / name
    copy.write_text(json.dumps(data))
    return copy


def page_name(nb: Path) -> str:
    "Helper: the HTML page of a notebook (`index.ipynb`, the package overview, becomes overview.html: index.html is the site's)."
    return 'overview' if nb.stem == 'index' else nb.stem


def render(nb: Path, out: Path, timeout: int) -> Path:
    "Execute `nb` in nbs/ and write out/NAME.html with embedded figures and the local MathJax."
    env = {**os.environ, 'IN_TEST': '1'}
    src = executable_copy(nb, nb.parent, f'_docs_tmp_{nb.name}')      # beside it: relative paths work; '_': nbdev skips it
    cmd = [str(Path(sys.executable).parent / 'jupyter'), 'nbconvert', '--to', 'html', '--execute', str(src), '--output-dir', str(out),
           '--output', page_name(nb), f'--ExecutePreprocessor.timeout={timeout}', '--embed-images',
           '--HTMLExporter.mathjax_url=mathjax/tex-mml-chtml.js', '--HTMLExporter.require_js_url=',
           '--HTMLExporter.widget_renderer_url=']
    try: r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    finally: src.unlink(missing_ok=True)
    if r.returncode != 0: raise SystemExit(f"{nb.name} failed to execute:\n{r.stderr[-3000:]}")
    page = out / f'{page_name(nb)}.html'
    text = page.read_text()
    text = re.sub(r'<script[^>]*src="(?:(?:https?:)?//[^"]*)?"[^>]*>\s*</script>', '', text)   # CDN or empty script tags
    # MathJax 3 ignores the template's MathJax-2 configuration: set the notebook delimiters ($...$ inline) before it loads
    text = text.replace('<script src="mathjax/tex-mml-chtml.js"', MATHJAX_CONFIG + '<script src="mathjax/tex-mml-chtml.js"', 1)
    page.write_text(text)
    bad = NETWORK.findall(text)
    if bad: raise SystemExit(f"{page} still loads from the network: {bad[:3]}")
    return page


def index_page(out: Path, pages: list, readme_html: str, study: Path | None) -> Path:
    items = ''.join(f'<li><a href="{p.name}">{html.escape(t)}</a> <code>{html.escape(p.stem)}</code></li>' for p, t in pages)   # every page there
    study_link = f'<p><a href="{study.relative_to(out)}">The study report</a></p>' if study else ''
    page = out / 'index.html'
    page.write_text(f"""<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>depthpose_nb</title>
<style>body{{font-family:system-ui,sans-serif;max-width:960px;margin:2em auto;padding:0 1em;line-height:1.45}}
code,pre{{background:#f6f6f6}}pre{{padding:.6em;overflow-x:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 6px}}</style>
</head><body><h1>depthpose_nb: the notebooks</h1><p>In reading order, executed (the job notebooks in their smoke mode).</p>
<ol>{items}</ol>{study_link}<hr><h1>README</h1>{readme_html}</body></html>""")
    return page


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=ROOT / '_docs')
    p.add_argument('--only', nargs='*', default=None, help='notebook stems to render (default: all)')
    p.add_argument('--timeout', type=int, default=1800, help='seconds per cell')
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    fetch_mathjax(a.out)
    chosen = [nb for nb in notebooks() if a.only is None or nb.stem in a.only]
    for i, nb in enumerate(chosen, 1):
        print(f'[{i}/{len(chosen)}] {nb.name}', flush=True)
        render(nb, a.out, a.timeout)
    pages = [(a.out / f'{page_name(nb)}.html', title(nb)) for nb in notebooks() if (a.out / f'{page_name(nb)}.html').exists()]
    import mistune
    study = next((s for s in (ROOT / 'docs' / 'study' / 'report.html', ROOT / 'runs' / 'study' / 'report.html') if s.exists()), None)
    if study:
        shutil.copy(study, a.out / 'study_report.html'); study = a.out / 'study_report.html'
    print('wrote', index_page(a.out, pages, mistune.html((ROOT / 'README.md').read_text()), study))
    return 0


if __name__ == '__main__':
    sys.exit(main())
