"""Every console script of settings.ini, given a bad input (a missing file or folder, an unknown option value, a bad
number): exit status 2 and one line on stderr (argparse's usage lines plus its one error line count as that one line),
never a traceback. Each case fails before any model work; each runs the script's `main` in its own process."""
import configparser, os, subprocess, sys
from pathlib import Path
import pytest

ROOT = Path(__file__).resolve().parents[1]


def console_scripts() -> dict:
    "settings.ini's console_scripts: {script name: module name under depthpose_nb}."
    ini = configparser.ConfigParser(); ini.read(ROOT / 'settings.ini')
    out = {}
    for entry in ini['DEFAULT']['console_scripts'].split():
        name, target = entry.split('=')
        module, func = target.split(':')
        assert func == 'main' and module.startswith('depthpose_nb.'), entry
        out[name] = module.split('.', 1)[1]
    return out


# Each case: (script, arguments, a text stderr must hold, or None). In the arguments, {ckpt} is a small valid checkpoint,
# {img} a small image, {tmp} the test's own folder (nothing in it unless the case puts it there), {dir} a folder there;
# {eigen}, {odom}, {pred}: depthpose-eval's data and prediction files (`inputs`).
CASES = [
    # depthpose-train: the settings are checked before any data or network. Every case names KITTI data that is not there
    # (TRAIN_SAFE), so that a check that is missing fails on the data, not by rendering the synthetic benchmark and training
    ('depthpose-train', ['--config', '{tmp}/missing.json'], 'missing.json: no such file'),
    ('depthpose-train', ['-p', 'ablation', 'fulll'], 'unknown ablation'),
    ('depthpose-train', ['-p', 'height', 'abc'], "'height'"),
    ('depthpose-train', ['-p', 'height', '-64'], 'height -64'),
    ('depthpose-train', ['-p', 'width', '100000'], 'MAX_IMAGE_SIDE'),
    ('depthpose-train', ['-p', 'batch_size', '0'], 'batch_size'),
    ('depthpose-train', ['-p', 'precision', 'fp8'], 'precision'),
    ('depthpose-train', ['--max-steps', 'abc'], '--max-steps'),
    ('depthpose-train', ['--max-steps', '-1'], '--max-steps'),
    ('depthpose-train', ['-p', 'init_from', '{tmp}/none.pt'], 'checkpoint not found'),
    ('depthpose-train', ['-p', 'data_path', '{tmp}/no_kitti_here'], 'no_kitti_here'),
    # a misspelt name, after -p or as a flag, names the nearest valid ones; a flag's value is read as -p reads it
    ('depthpose-train', ['-p', 'batchsize', '4'], "unknown setting 'batchsize'; did you mean 'batch_size'?"),
    ('depthpose-train', ['-p', 'ablaton', 'full'], "unknown setting 'ablaton'; did you mean 'ablation'?"),
    ('depthpose-train', ['--bach-size', '4'], "unrecognized option '--bach-size'; did you mean '--batch-size'?"),
    ('depthpose-train', ['--batch_size', '0'], 'batch_size must be >= 1'),
    ('depthpose-train', ['--height', '-64'], 'height -64 ->'),
    ('depthpose-train', ['--smoke', 'maybe'], "'smoke' must be of type bool"),
    # depthpose-eval
    ('depthpose-eval', ['--checkpoint', '{tmp}/none.pt', '--dataset', 'synthetic', '--data-path', '{dir}'], 'checkpoint not found'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{tmp}/no_data'], 'no_data'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'nuscenes', '--data-path', '{dir}'], '--dataset'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--align', 'affine'], '--align'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--height', 'abc'], '--height'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--height', '-64'], 'height -64'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--width', '100000'], 'MAX_IMAGE_SIDE'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--batch-size', '0'], '--batch-size'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--max-images', '-1'], '--max-images'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--num-workers', '-1'], '--num-workers'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--max-depth', '-80'], 'max_depth'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'synthetic', '--data-path', '{dir}', '--device', 'tpu'], 'device'),
    # depthpose-eval --pred / --save-pred: {eigen} is a KITTI Eigen fixture (3 split lines), {odom} a KITTI odometry one
    # (sequence 09, 5 frames), {pred} a folder of prediction files, good and bad (see `inputs`)
    ('depthpose-eval', ['--dataset', 'kitti', '--data-path', '{eigen}'], 'give --checkpoint CKPT'),
    ('depthpose-eval', ['--pred', '{pred}/good.npy', '--checkpoint', '{ckpt}', '--dataset', 'kitti', '--data-path', '{eigen}'],
     '--checkpoint does not apply'),
    ('depthpose-eval', ['--pred', '{pred}/good.npy', '--data-path', '{eigen}'], '--pred needs --dataset'),
    ('depthpose-eval', ['--pred', '{pred}/good.npy', '--dataset', 'make3d', '--data-path', '{eigen}'], 'needs dataset kitti'),
    ('depthpose-eval', ['--pred', '{tmp}/none.npy', '--dataset', 'kitti', '--data-path', '{eigen}'], 'disparity file not found'),
    ('depthpose-eval', ['--pred', '{pred}/text.npy', '--dataset', 'kitti', '--data-path', '{eigen}'], 'is not a NumPy .npy / .npz file'),
    ('depthpose-eval', ['--pred', '{pred}/flat.npy', '--dataset', 'kitti', '--data-path', '{eigen}'], 'must be an (N, H, W) array'),
    ('depthpose-eval', ['--pred', '{pred}/four.npy', '--dataset', 'kitti', '--data-path', '{eigen}'], 'holds 4 disparity maps but the split'),
    ('depthpose-eval', ['--pred', '{pred}/nan.npy', '--dataset', 'kitti', '--data-path', '{eigen}'], 'holds NaN or inf'),
    ('depthpose-eval', ['--pred', '{pred}/neg.npy', '--dataset', 'kitti', '--data-path', '{eigen}'], 'holds a disparity <= 0'),
    ('depthpose-eval', ['--pred', '{pred}/cols', '--dataset', 'kitti_odom', '--data-path', '{odom}', '--sequences', '09'],
     'expected 12 numbers'),
    ('depthpose-eval', ['--pred', '{pred}/lines', '--dataset', 'kitti_odom', '--data-path', '{odom}', '--sequences', '09'],
     'has 4 poses but sequence 09 has 5 frames'),
    ('depthpose-eval', ['--pred', '{tmp}/no_poses', '--dataset', 'kitti_odom', '--data-path', '{odom}', '--sequences', '09'],
     'folder of predicted pose files not found'),
    ('depthpose-eval', ['--checkpoint', '{ckpt}', '--dataset', 'kitti', '--data-path', '{eigen}', '--save-pred', '{tmp}/d.txt'],
     'ending in .npy'),
    # depthpose-predict
    ('depthpose-predict', ['{tmp}/missing.png', '--checkpoint', '{ckpt}', '--out', '{tmp}/o'], 'input not found'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{tmp}/none.pt', '--out', '{tmp}/o'], 'checkpoint not found'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--height', 'abc'], '--height'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--height', '-64'], 'height -64'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--width', '100000'], 'MAX_IMAGE_SIDE'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--batch-size', '0'], '--batch-size'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--scale', 'nan'], '--scale'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--scale', '-1'], '--scale'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--intrinsics', '500,500'], '--intrinsics'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{tmp}/o', '--device', 'tpu'], 'device'),
    ('depthpose-predict', ['{img}', '--checkpoint', '{ckpt}', '--out', '{img}'], str('{img}')),
    # depthpose-export
    ('depthpose-export', ['--checkpoint', '{tmp}/none.pt', '--out', '{tmp}/d.onnx'], 'checkpoint not found'),
    ('depthpose-export', ['--checkpoint', '{ckpt}', '--out', '{tmp}/d.tflite', '--format', 'tflite'], '--format'),
    ('depthpose-export', ['--checkpoint', '{ckpt}', '--out', '{tmp}/d.pt', '--format', 'torchscript', '--height', 'abc'], '--height'),
    ('depthpose-export', ['--checkpoint', '{ckpt}', '--out', '{tmp}/d.pt', '--format', 'torchscript', '--height', '-64'], 'height -64'),
    ('depthpose-export', ['--checkpoint', '{ckpt}', '--out', '{tmp}/d.pt', '--format', 'torchscript', '--width', '100000'], 'MAX_IMAGE_SIDE'),
    ('depthpose-export', ['--checkpoint', '{ckpt}', '--out', '{dir}', '--format', 'torchscript'], 'is a folder'),
    ('depthpose-export', ['--checkpoint', '{ckpt}', '--out', '{img}', '--format', 'torchscript'], '--force'),
    # depthpose-study: nothing trains (no plan in {tmp}; the numbers are checked before the plan is read)
    ('depthpose-study', ['--results', '{tmp}/no_results', 'status'], 'not found'),
    ('depthpose-study', ['--results', '{tmp}/no_results', 'train'], 'invalid choice'),
    ('depthpose-study', ['--results', '{tmp}/no_results', 'run', '--max-runs', 'abc'], '--max-runs'),
    ('depthpose-study', ['--results', '{tmp}/no_results', 'run', '--max-runs', '-1'], '--max-runs'),
    ('depthpose-study', ['--results', '{tmp}/no_results', 'run', '--max-runs', '0'], '--max-runs'),
    ('depthpose-study', ['--results', '{tmp}/no_results', 'run', '--until', 'soon'], '--until takes a UTC time HH:MM'),
    # depthpose-fingerprint: no file or number options (--at COMMIT would run git worktree add: left out here)
    ('depthpose-fingerprint', ['--parts', '--bogus'], 'unrecognized arguments'),
    ('depthpose-fingerprint', ['--at'], '--at'),
]


TRAIN_SAFE = ['-p', 'dataset', 'kitti', '-p', 'data_path', '{tmp}/no_kitti', '-p', 'out_dir', '{tmp}/run', '-p', 'progress', 'False']


def test_every_console_script_has_cases():
    assert sorted(console_scripts()) == sorted({c[0] for c in CASES})


@pytest.fixture(scope='module')
def inputs(tmp_path_factory):
    """A small valid checkpoint (64x64) and a small PNG, shared by the cases; for depthpose-eval --pred, a KITTI Eigen
    fixture, a KITTI odometry fixture and prediction files: good.npy (3 maps, as the split), and bad ones."""
    import cv2, numpy as np
    from depthpose_nb import checkpoint, config, eval_fixtures, fixtures
    from depthpose_nb.data import write_kitti_poses
    root = tmp_path_factory.mktemp('cli_inputs')
    cfg = config.validate(dict(height=64, width=64, progress=False))
    dn, pn = checkpoint.build_networks(checkpoint.architecture(cfg))
    ckpt = checkpoint.save_checkpoint(root / 'last.pt', cfg, dn, pn)
    img = root / 'frame.png'; cv2.imwrite(str(img), np.zeros((64, 64, 3), np.uint8))
    eigen = eval_fixtures.write_eigen_fixture(root / 'kitti')['root']
    gt_poses = fixtures.write_odometry_sequence(root / 'odom', '09', n_frames=5)
    pred = root / 'pred'; pred.mkdir()
    good = np.full((3, 16, 48), 0.5, np.float32)
    np.save(pred / 'good.npy', good); np.save(pred / 'flat.npy', good[0]); np.save(pred / 'four.npy', np.concatenate([good, good[:1]]))
    nan = good.copy(); nan[1, 2, 3] = np.nan; np.save(pred / 'nan.npy', nan)
    neg = good.copy(); neg[2, 0, 0] = -1.; np.save(pred / 'neg.npy', neg)
    (pred / 'text.npy').write_text('0.5 0.5 0.5\n')
    (pred / 'cols').mkdir(); (pred / 'cols' / '09.txt').write_text('1 0 0 0 0 1 0 0 0 0 1\n' * 5)
    write_kitti_poses(pred / 'lines' / '09.txt', gt_poses[:4])
    return dict(ckpt=str(ckpt), img=str(img), eigen=str(eigen), odom=str(root / 'odom'), pred=str(pred))


def is_one_error_line(err: str, prog: str) -> bool:
    """One non-empty line, or argparse's form: 'usage: ...' (with its indented continuation lines), then 'PROG: error: ...'
    (PROG with its subcommand for a subcommand's own arguments, e.g. 'depthpose-study run: error: ...')."""
    lines = err.splitlines()
    if not err.endswith('\n') or 'Traceback' in err or not lines: return False
    if lines[0].startswith('usage:'):
        head, _, msg = lines[-1].partition(': error: ')
        return all(l.startswith(' ') for l in lines[1:-1]) and head.split(' ')[0] == prog and bool(msg.strip())
    return len(lines) == 1 and bool(lines[0].strip())


@pytest.mark.parametrize('script,args,needle', CASES, ids=[f"{c[0]}:{' '.join(c[1])}" for c in CASES])
def test_a_bad_input_is_exit_2_and_one_line(script, args, needle, inputs, tmp_path):
    module = console_scripts()[script]
    (tmp_path / 'folder').mkdir()
    fill = lambda s: s.format(tmp=tmp_path, dir=tmp_path / 'folder', **inputs)
    argv = [fill(a) for a in (TRAIN_SAFE + args if script == 'depthpose-train' else args)]
    before = sorted(p.name for p in tmp_path.iterdir())
    code = f'import sys; from depthpose_nb.{module} import main; sys.exit(main(sys.argv[1:]))'
    env = {**os.environ, 'PYTHONPATH': str(ROOT), 'OMP_NUM_THREADS': '1', 'CUDA_VISIBLE_DEVICES': ''}
    r = subprocess.run([sys.executable, '-c', code, *argv], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 2, (r.returncode, r.stderr[-3000:])
    assert is_one_error_line(r.stderr, script), r.stderr[-3000:]
    assert fill(needle) in r.stderr, (fill(needle), r.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == before               # nothing written where it was refused


# --- the data scripts (data_scripts/*.py; not console scripts): the same rule, exit status 2 and one line on stderr ---
# No case reaches the outside network: every one runs with its proxy at 127.0.0.1:9 (the discard port, where nothing
# listens), so an https URL fails as it does without a network, and a --mirror there refuses the connection itself.

REFUSED = 'http://127.0.0.1:9'
OFFLINE = {'https_proxy': REFUSED, 'http_proxy': REFUSED, 'HTTPS_PROXY': REFUSED, 'HTTP_PROXY': REFUSED, 'no_proxy': '',
           'NO_PROXY': ''}
S3 = 'https://s3.eu-central-1.amazonaws.com/avg-kitti/'
NO_NETWORK = ['Connection refused', 'Check the network connection and the proxy settings']

# Each case: (script, arguments, files put under {tmp} first ({path: bytes}), texts stderr must hold). Nothing under {tmp}
# changes: a partial download (.part) is kept for the rerun to resume.
DATA_CASES = [
    ('prepare_kitti_raw.py', ['--out', '{tmp}/k'], {},
     ['cannot reach https://raw.githubusercontent.com/nianticlabs/monodepth2/master/splits/kitti_archives_to_download.txt',
      *NO_NETWORK, '--offline-list']),
    ('prepare_kitti_raw.py', ['--out', '{tmp}/k', '--offline-list', '--drives', '2011_09_26_drive_0001'], {},
     [f'cannot reach {S3}raw_data/2011_09_26_calib.zip', *NO_NETWORK, '--mirror',
      'download 2011_09_26_calib.zip by hand into {tmp}/k/archives']),
    ('prepare_kitti_raw.py', ['--out', '{tmp}/k', '--offline-list', '--mirror', REFUSED + '/kitti', '--allow-http'], {},
     [f'cannot reach {REFUSED}/kitti/raw_data/2011_09_26_calib.zip', *NO_NETWORK]),
    ('prepare_kitti_odometry.py', ['--out', '{tmp}/o'], {},
     [f'cannot reach {S3}data_odometry_color.zip', *NO_NETWORK, '--mirror', 'by hand into {tmp}/o/archives']),
    ('prepare_kitti_odometry.py', ['--out', '{tmp}/o', '--mirror', REFUSED, '--allow-http'],
     {'o/archives/data_odometry_color.zip.part': b'x' * 1000},
     [f'cannot reach {REFUSED}/data_odometry_color.zip', *NO_NETWORK, 'data_odometry_color.zip.part', 'kept', 'resume']),
    ('prepare_make3d.py', ['--out', '{tmp}/m'], {},
     ['cannot reach https://www.cs.cornell.edu/~asaxena/learningdepth/Test134.tar.gz', *NO_NETWORK, '--mirror']),
    ('prepare_make3d.py', ['--out', '{tmp}/m', '--mirror', REFUSED, '--allow-http'], {},
     [f'cannot reach {REFUSED}/Test134.tar.gz', *NO_NETWORK]),
    ('prepare_cityscapes.py', ['--out', '{tmp}/c', '--archive', '{tmp}/camera_trainvaltest.zip'], {}, ['archive not found']),
    ('prepare_cityscapes.py', ['--out', '{tmp}/c'], {}, ['--archive']),
    ('make_synthetic.py', ['--root', '{tmp}/mine', '--height', '32', '--width', '96', '--frames', '3'],
     {'mine/notes.txt': b'mine'}, ['{tmp}/mine is not empty', 'nothing was touched']),
]


def tree(root: Path) -> dict:
    "{relative path: bytes} of every file under `root`."
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob('*')) if p.is_file()}


def run_data_script(name, argv, tmp_path, prelude=''):
    """Run data_scripts/NAME as `python NAME ARGS` would (its `__main__` block), with the unreachable proxy; `prelude`: Python
    run first in that process (to make the disk look full)."""
    script = ROOT / 'data_scripts' / name
    code = f'import runpy, sys\n{prelude}\nsys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name="__main__")'
    env = {**os.environ, **OFFLINE, 'PYTHONPATH': str(ROOT), 'OMP_NUM_THREADS': '1', 'CUDA_VISIBLE_DEVICES': ''}
    return subprocess.run([sys.executable, '-c', code, str(script), *map(str, argv)], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=300)


@pytest.mark.parametrize('script,args,files,needles', DATA_CASES, ids=[f"{c[0]}:{' '.join(c[1])}" for c in DATA_CASES])
def test_a_data_script_that_cannot_go_on_is_exit_2_and_one_line(script, args, files, needles, tmp_path):
    for rel, data in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True); (tmp_path / rel).write_bytes(data)
    fill = lambda s: s.format(tmp=tmp_path)
    before = tree(tmp_path)
    r = run_data_script(script, [fill(a) for a in args], tmp_path)
    assert r.returncode == 2, (r.returncode, r.stderr[-3000:])
    assert is_one_error_line(r.stderr, script), r.stderr[-3000:]
    assert r.stderr.startswith(f'{script}: error: ') or r.stderr.startswith('usage:'), r.stderr
    for n in needles: assert fill(n) in r.stderr, (fill(n), r.stderr)
    assert tree(tmp_path) == before                                          # nothing written, a .part kept as it was


def _camera_zip(path, corrupt=False):
    "A small Cityscapes camera_trainvaltest.zip (stored, not deflated); `corrupt`: one byte of a member's data flipped."
    import json, zipfile
    body = json.dumps({'intrinsic': {'fx': 70.7, 'fy': 70.8, 'u0': 34.3, 'v0': 16.0}}).encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, 'w') as z: z.writestr('camera/train/aachen/aachen_000001_000019_camera.json', body)
    if corrupt:
        b = bytearray(path.read_bytes()); b[b.index(b'"fx"')] ^= 1; path.write_bytes(bytes(b))
    return path


def test_a_corrupt_cityscapes_archive_records_no_digest_and_its_good_copy_is_accepted(tmp_path):
    import hashlib
    out = tmp_path / 'cs'
    bad = _camera_zip(tmp_path / 'bad' / 'camera_trainvaltest.zip', corrupt=True)
    r = run_data_script('prepare_cityscapes.py', ['--out', out, '--archive', bad], tmp_path)
    assert r.returncode == 2 and is_one_error_line(r.stderr, 'prepare_cityscapes.py'), (r.returncode, r.stderr)
    assert 'corrupt' in r.stderr and str(bad) in r.stderr and 'not recorded' in r.stderr, r.stderr
    assert not (out / 'SHA256SUMS').exists() and not (out / 'camera').exists()
    assert bad.exists()                                                      # the user's own file: left where it was
    good = _camera_zip(tmp_path / 'good' / 'camera_trainvaltest.zip')
    r = run_data_script('prepare_cityscapes.py', ['--out', out, '--archive', good], tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    digest = hashlib.sha256(good.read_bytes()).hexdigest()
    assert (out / 'SHA256SUMS').read_text() == f'{digest}  camera_trainvaltest.zip\n'
    assert (out / 'camera' / 'train' / 'aachen' / 'aachen_000001_000019_camera.json').exists()


def test_make_synthetic_on_a_full_disk_is_one_line_before_it_writes(tmp_path):
    full = 'import shutil; real = shutil.disk_usage; shutil.disk_usage = lambda p: real(p)._replace(free=20_000)'
    r = run_data_script('make_synthetic.py', ['--root', tmp_path / 'syn', '--height', '32', '--width', '96', '--frames', '3',
                                              '--train-sequences', '1', '--workers', '1'], tmp_path, prelude=full)
    assert r.returncode == 2 and is_one_error_line(r.stderr, 'make_synthetic.py'), (r.returncode, r.stderr)
    for n in ('not enough disk space', str(tmp_path / 'syn'), 'its 9 missing frames (32 x 96) need about 140.1 kB, 20.0 kB free', '--root'): assert n in r.stderr, (n, r.stderr)
    assert not list(tmp_path.iterdir())
