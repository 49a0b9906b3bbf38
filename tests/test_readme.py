"""The README as a new reader meets it: short, every command in it a command that exists and parses, its Python
snippet runs, and its numbers are those of the files it cites (the study's status line: tests/test_results.py)."""
import json, os, re, shlex, shutil, subprocess, sys
from pathlib import Path
import numpy as np
import pytest
from depthpose_nb.command_times import readme_table
from depthpose_nb.ledger import BENCH_TABLES

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / 'README.md').read_text()


def blocks(lang: str) -> list:
    "The README's fenced code blocks in `lang`."
    return re.findall(rf'^```{lang}\n(.*?)^```', README, flags=re.M | re.S)


def test_readme_is_short():
    words = len(re.sub(r'[`*#|]', ' ', README).split())
    assert words <= 1500, f'the README has {words} words (at most 1,500: the rest belongs in docs/usage.md or CONTRIBUTING.md)'


def test_readme_opens_with_results():
    first = README.split('\n## ')[1]
    assert first.startswith('Results'), 'the first section of the README is its measured results'


# ---- commands -------------------------------------------------------------------------------------------------------
SHIM = '''#!/bin/sh
exec python3 -c 'import json, sys; print(json.dumps(sys.argv[1:]))' "$(basename "$0")" "$@" >> "$CALLS"
'''
TOOLS = ('depthpose-train', 'depthpose-eval', 'depthpose-predict', 'depthpose-export', 'depthpose-study', 'python', 'papermill',
         'tensorboard')


def doc_calls(tmp_path, doc: Path) -> list:
    """Every command of `doc`'s bash blocks as it would run (variables and loops expanded by bash itself): the blocks run,
    in order as one script, in `tmp_path` with `.venv/bin/*`, `make` and `torchrun` replaced by stubs that record argv."""
    calls = tmp_path / 'calls.jsonl'
    bin_ = tmp_path / '.venv' / 'bin'; bin_.mkdir(parents=True, exist_ok=True)
    for t in TOOLS + ('make', 'torchrun'):
        (bin_ / t).write_text(SHIM); (bin_ / t).chmod(0o755)
    env = {**os.environ, 'CALLS': str(calls), 'PATH': f"{bin_}:{os.environ['PATH']}"}
    text = doc.read_text()
    script = '\n'.join(re.findall(r'^```bash\n(.*?)^```', text, flags=re.M | re.S))
    r = subprocess.run(['bash', '-ec', script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f'the bash blocks of {doc.name} fail to run as a script:\n{r.stderr}'
    return [json.loads(l) for l in calls.read_text().splitlines()] if calls.exists() else []


def make_targets() -> set:
    return set(re.findall(r'^([\w-]+):', (ROOT / 'Makefile').read_text(), flags=re.M))


def options_in_help(argv: list):
    "The `--options` of `argv` are all named in its command's `--help` (for commands whose parser is built inside main)."
    tool, args = argv[0], argv[1:]
    cmd = [sys.executable, str(ROOT / args[0])] if tool == 'python' else [str(Path(sys.executable).parent / tool)]
    usage = subprocess.run([*cmd, '--help'], capture_output=True, text=True, timeout=120).stdout
    unknown = [a.split('=')[0] for a in args if a.startswith('--') and a.split('=')[0] not in usage]
    assert usage and not unknown, f'{shlex.join(argv)}: no option {unknown} in its --help'


def train_params(args: list) -> list:
    "The `-p NAME VALUE` triples of a papermill command line (the `-y` YAML ones are papermill's to parse)."
    out, i = [], 0
    while i < len(args):
        if args[i] == '-p': out += args[i:i + 3]; i += 3
        else: i += 1
    return out


def check_call(argv: list):
    "Raise (or exit non-zero) unless `argv` is a command this repository has and its arguments parse."
    tool, args = argv[0], argv[1:]
    if tool == 'make':
        targets = [a for a in args if '=' not in a]
        assert targets and set(targets) <= make_targets(), f'make {args}: no such target'
        mk = (ROOT / 'Makefile').read_text()
        for a in args:
            if '=' in a:
                name, value = a.split('=', 1)
                assert re.search(rf'^{name} \?=', mk, flags=re.M), f'make {a}: the Makefile has no variable {name}'
                if name == 'ARGS': check_call(['depthpose-train', *train_params(shlex.split(value))])
                if name == 'ABLATION': check_call(['depthpose-train', '-p', 'ablation', value])
        return
    if tool == 'torchrun':
        inner = args[args.index('--no-python') + 1:]
        return check_call([Path(inner[0]).name, *inner[1:]])
    if tool == 'papermill':
        nb = next(a for a in args if not a.startswith('-'))           # its options (--log-output) come before it
        assert (ROOT / nb).is_file(), f'papermill {nb}: no such notebook'
        if Path(nb).name == 'train.ipynb': check_call(['depthpose-train', *train_params(args)])
        return
    if tool == 'depthpose-train':
        from depthpose_nb import launch
        launch.parse_command(args)
    elif tool == 'depthpose-eval':
        from depthpose_nb import evaluate
        evaluate.build_parser().parse_args(args)
    elif tool == 'depthpose-predict':
        from depthpose_nb import predict
        predict.build_parser().parse_args(args)
    elif tool == 'python':
        assert (ROOT / args[0]).is_file(), f'{args[0]}: no such script'
        options_in_help(argv)
    elif tool in ('depthpose-export', 'depthpose-study', 'tensorboard'): options_in_help(argv)
    else: raise AssertionError(f'{tool}: the test does not know how to check this command')


@pytest.mark.parametrize('doc', ['README.md', 'docs/usage.md'])
def test_every_documented_command_exists_and_parses(tmp_path, doc):
    calls = doc_calls(tmp_path, ROOT / doc)
    assert len(calls) >= 4, calls
    for c in calls:
        try: check_call(c)
        except SystemExit as e: raise AssertionError(f'{doc}: the command {shlex.join(c)} does not parse (exit {e.code})')


def test_readme_shows_the_papermill_command_of_make_train():
    "The main job's papermill command, as the README gives it, is the one `make train` runs (`make -n`: nothing runs)."
    made = [l.strip() for l in subprocess.run(['make', '-n', 'train'], cwd=ROOT, capture_output=True, text=True,
                                              check=True).stdout.splitlines() if 'papermill' in l]
    assert len(made) == 1 and any(made[0] in b for b in blocks('bash')), f"the README should show make train's command: {made}"


def test_check_call_catches_a_wrong_command():
    "The checker itself: a misspelt parameter, option, target or script fails."
    for bad in (['depthpose-train', '-p', 'ablaton', 'full'], ['depthpose-eval', '--checkpont', 'x'], ['make', 'trian'],
                ['python', 'data_scripts/prepare_kitti.py'], ['make', 'train', 'ABLATION=fulll'],
                ['python', 'data_scripts/prepare_kitti_raw.py', '--outt', 'x']):
        with pytest.raises((AssertionError, SystemExit)): check_call(bad)


def test_readme_python_snippet_runs(tmp_path, monkeypatch):
    "The snippet, verbatim, in a folder holding the files it names: a monodepth2 model folder, an image and a video."
    import cv2, torch
    from depthpose_nb import fixtures, networks
    (snippet,) = blocks('python')
    torch.manual_seed(0)
    fixtures.write_monodepth2_layout(tmp_path / 'models' / 'mono_640x192', networks.DepthNet(18).eval(),
                                     networks.PoseNet('resnet').eval(), height=64, width=128)
    media = fixtures.write_media_inputs(tmp_path / 'media')
    cv2.imwrite(str(tmp_path / 'street.jpg'), cv2.imread(str(media['one.png'])))
    shutil.copy(media['clip.mp4'], tmp_path / 'my_drive.mp4')
    monkeypatch.chdir(tmp_path)
    scope = {}
    exec(compile(snippet, 'README.md', 'exec'), scope)
    test_depth, depths, poses = scope['depth'], scope['depths'], scope['poses']
    assert test_depth.shape == (50, 90) and test_depth.dtype == np.float32 and np.all(test_depth > 0)
    assert len(depths) == 5 and poses.shape == (5, 4, 4) and np.allclose(poses[0], np.eye(4))


# ---- numbers --------------------------------------------------------------------------------------------------------
def test_takeoff_number_is_the_files():
    data = json.loads((ROOT / BENCH_TABLES / 'takeoff.json').read_text())
    runs, line = data['runs'], data['settings']['takeoff']          # the file's own take-off rule (0.75 x untrained)
    rows = {r['run'].split(':')[0] for r in runs}
    took = sum(r['mid']['step'] <= 200 and r['mid']['abs_rel'] < line * r['before']['abs_rel'] for r in runs)
    seeds = {r['seed'] for r in runs}
    want = f'within 200 steps on **{took} of {len(runs)} runs** ({len(rows)} rows x {len(seeds)} seeds'
    assert want in README and f'below {line:g} x the untrained' in README, f'the README should say: {want}, at {line:g} x'
    assert f'`{BENCH_TABLES}/takeoff.md`' in README, f'the README should cite the table it reads, {BENCH_TABLES}/takeoff.md'


def test_monodepth2_speed_numbers_are_the_files():
    e = json.loads((ROOT / BENCH_TABLES / 'monodepth2_step.json').read_text())['entries']
    for preset in ('baseline', 'full'):
        want = f"**{e[preset]['relative_to_monodepth2']:.2f}x**"
        assert want in README, f'the README should give {preset} at {want} of monodepth2 ({BENCH_TABLES}/monodepth2_step.json)'
    assert f'`{BENCH_TABLES}/monodepth2_step.md`' in README, f'the README should cite {BENCH_TABLES}/monodepth2_step.md'


def test_cost_table_is_the_files():
    entries = json.loads((ROOT / BENCH_TABLES / 'command_times.json').read_text())
    want = readme_table(entries)
    assert want in README, f'the README cost table should read (command_times.readme_table, benchmarks/command_times.py --readme):\n{want}'
    assert f'`{BENCH_TABLES}/command_times.md`' in README, f'the README should cite {BENCH_TABLES}/command_times.md'
