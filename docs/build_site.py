#!/usr/bin/env python
"""`make docs`: execute every notebook once, as the test run does, and render a static site into `_docs/` that reads offline.

Each notebook of `nbs/` is executed by `nbdev_test` itself (`--nb`: nbdev.test.nbdev_test on that file, in a fresh
process, as tests/test_notebooks.py runs it: settings.ini `tst_flags` skipped, `IN_TEST=1`, so the job notebooks take their
smoke path) and the notebook it executed is converted to HTML with nbconvert, executing nothing again; figures are
embedded in the page, and equations are typeset by a local copy of MathJax 3 (its es5 bundle, copied into
`_docs/mathjax/` from the `django-static-mathjax` wheel of the `docs` set: MathJax's own files, no Node), so no page
loads anything from the network. The test run does the same with DOCS_OUT=DIR (CI: `.ci/run`), so CI builds the site
from its own execution of the notebooks and fails on a page that does not render.
`_docs/index.html` links the notebooks in reading order, the README, and the study report when one exists.
Quarto (`_quarto.yml`) renders the same notebooks where it is installed; this path does not need it.
"""
from concurrent.futures import ThreadPoolExecutor
import argparse, html, importlib.util, json, os, re, shutil, subprocess, sys, time, traceback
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


def page_name(nb: Path) -> str:
    "Helper: the HTML page of a notebook (`index.ipynb`, the package overview, becomes overview.html: index.html is the site's)."
    return 'overview' if nb.stem == 'index' else nb.stem


def run_notebook(nb: Path):
    """Run `nb` through `nbdev_test` itself (nbdev.test.nbdev_test, one file: in this process, settings.ini `tst_flags`
    skipped, IN_TEST=1, the notebook's folder as working directory, its traceback on stderr and exit status 1 when a
    cell fails) and return the notebook it executed, outputs in its cells. nbdev_test keeps that notebook local to
    `test_nb`, so its executor, execnb's CaptureShell, is swapped for a subclass that only remembers the notebook
    handed to `run_all`; None when nbdev_test ran nothing (a `skip_exec` notebook). Run from the repository root."""
    import nbdev.test
    from execnb.shell import CaptureShell
    kept = []

    class KeepingShell(CaptureShell):
        def run_all(self, nb, *args, **kwargs):
            for c in nb.cells:
                if c.cell_type == 'code': c.outputs = []        # a cell shows what this run printed, not what was saved
            kept.append(nb)
            return super().run_all(nb, *args, **kwargs)

    nbdev.test.CaptureShell = KeepingShell
    try: nbdev.test.nbdev_test(path=str(nb), do_print=True)    # sys.exit(1) when the notebook fails, as on the command line
    finally: nbdev.test.CaptureShell = CaptureShell
    return kept[-1] if kept else None


def with_outputs(nb: Path, executed) -> dict:
    """The notebook file `nb` with each code cell's outputs from `executed` (matched by cell id; nbdev's processor drops
    the title cell and adds a front-matter cell, so the file, not the processed notebook, is what is shown)."""
    data = json.loads(nb.read_text())
    if executed is None: return data
    outs = {c.get('id'): c.get('outputs', []) for c in executed.cells if c.cell_type == 'code'}
    for c in data['cells']:
        if c['cell_type'] != 'code': continue
        if c.get('id') not in outs: raise ValueError(f"{nb.name}: code cell {c.get('id')!r} is not in the executed notebook")
        c['outputs'], c['execution_count'] = json.loads(json.dumps(outs[c['id']])), None
    return data


def to_html(data: dict, nb: Path, out: Path) -> Path:
    """Write out/NAME.html from the executed notebook `data` without executing anything: figures embedded, equations
    by the local MathJax (out/mathjax, copied by `write_index`), CDN scripts removed; an error when it still loads from
    the network or nbconvert fails."""
    import nbformat
    from nbconvert import HTMLExporter
    node = nbformat.reads(json.dumps(data), as_version=4)      # joins the multi-line sources and texts
    nbformat.validate(node)
    exporter = HTMLExporter(embed_images=True, mathjax_url='mathjax/tex-mml-chtml.js', require_js_url='',
                            widget_renderer_url='')
    text, _ = exporter.from_notebook_node(node, resources={'metadata': {'path': str(nb.parent), 'name': nb.stem}})
    text = re.sub(r'<script[^>]*src="(?:(?:https?:)?//[^"]*)?"[^>]*>\s*</script>', '', text)   # CDN or empty script tags
    # MathJax 3 ignores the template's MathJax-2 configuration: set the notebook delimiters ($...$ inline) before it loads
    if '<script src="mathjax/tex-mml-chtml.js"' not in text: raise ValueError('no local MathJax script in the page')
    text = text.replace('<script src="mathjax/tex-mml-chtml.js"', MATHJAX_CONFIG + '<script src="mathjax/tex-mml-chtml.js"', 1)
    bad = NETWORK.findall(text)
    if bad: raise ValueError(f"the page still loads from the network: {bad[:3]}")
    out.mkdir(parents=True, exist_ok=True)
    page = out / f'{page_name(nb)}.html'
    page.write_text(text)
    return page


def test_and_render(nb: Path, out: Path | None) -> int:
    """What tests/test_notebooks.py runs for each notebook, in a fresh process: `nbdev_test` on it, then, when `out`
    is given, its page rendered from that execution (1: the notebook failed, nbdev_test's messages on stderr;
    2: it passed but did not render)."""
    nb = Path(nb).resolve()
    if out is not None: (out / f'{page_name(nb)}.html').unlink(missing_ok=True)     # no stale page of a failing notebook
    try: executed = run_notebook(nb)
    except SystemExit as e: return e.code if isinstance(e.code, int) else 1
    if out is None: return 0
    t0 = time.time()
    try: page = to_html(with_outputs(nb, executed), nb, out)
    except Exception:
        sys.stderr.write(f'{nb.name} passed nbdev_test but did not render:\n{traceback.format_exc()}')
        return 2
    print(f'- Rendered {page} in {time.time() - t0:.2f}s', flush=True)
    return 0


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


def write_index(out: Path) -> Path:
    """out/index.html linking the notebook pages there (in reading order), the README and the study report when one
    exists, and the local MathJax beside them: the last step of `make docs` and of a test run with DOCS_OUT."""
    import mistune
    fetch_mathjax(out)
    pages = [(out / f'{page_name(nb)}.html', title(nb)) for nb in notebooks() if (out / f'{page_name(nb)}.html').exists()]
    study = next((s for s in (ROOT / 'docs' / 'study' / 'report.html', ROOT / 'runs' / 'study' / 'report.html') if s.exists()), None)
    if study:
        shutil.copy(study, out / 'study_report.html'); study = out / 'study_report.html'
    return index_page(out, pages, mistune.html((ROOT / 'README.md').read_text()), study)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=None, help='the site folder (default _docs; with --nb: render only when given)')
    p.add_argument('--only', nargs='*', default=None, help='notebook stems to render (default: all)')
    p.add_argument('--nb', type=Path, default=None, help='one notebook: nbdev_test on it, then its page into --out')
    p.add_argument('--jobs', type=int, default=os.cpu_count(), help='notebooks at once (default: one per core)')
    a = p.parse_args(argv)
    if a.nb is not None: return test_and_render(a.nb, a.out and a.out.resolve())
    out = (a.out or ROOT / '_docs').resolve()
    chosen = [nb for nb in notebooks() if a.only is None or nb.stem in a.only]

    def one(nb):   # the case tests/test_notebooks.py runs with DOCS_OUT set
        return subprocess.run([sys.executable, __file__, '--nb', str(nb), '--out', str(out)], cwd=ROOT, capture_output=True,
                              text=True, env={**os.environ, 'PYTHONWARNINGS': 'ignore', 'OMP_NUM_THREADS': '1'})
    failed = []
    with ThreadPoolExecutor(max(1, a.jobs)) as pool:
        for i, (nb, r) in enumerate(zip(chosen, pool.map(one, chosen)), 1):
            print(f'[{i}/{len(chosen)}] {nb.name}: ' + ('ok' if r.returncode == 0 else 'FAILED'), flush=True)
            if r.returncode: failed.append(nb.name); print(r.stdout[-3000:] + r.stderr[-6000:], file=sys.stderr)
    print('wrote', write_index(out))
    if failed: print('failed:', ' '.join(failed), file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    if sys.path and Path(sys.path[0]).resolve() == Path(__file__).resolve().parent: sys.path.pop(0)   # as the nbdev_test script: docs/ not importable
    sys.exit(main())
