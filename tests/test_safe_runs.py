"""Safe runs: no code is run from a checkpoint file on any path that reads one (resume, init_from, depthpose-eval)."""
import builtins, json, re, subprocess, sys
from pathlib import Path
import pytest, torch
from depthpose_nb import checkpoint, training


class Payload:
    "Unpickling this creates a file: it stands for any code a hostile checkpoint could run."
    def __init__(self, marker): self.marker = str(marker)
    def __reduce__(self): return (builtins.open, (self.marker, 'w'))


def crafted(path, marker):
    cfg = training.TrainConfig()
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(dict(format=checkpoint.CKPT_FORMAT, architecture=checkpoint.architecture(cfg), config={}, epoch=0, step=0,
                    depth_net=Payload(marker), pose_net={}), path)
    return path


def smoke(tmp_path_factory, out, **kw):
    data = tmp_path_factory.getbasetemp() / 'data' / 'synthetic'          # the tiny benchmark the other tests share
    return training.smoke_config(training.validate({**dict(ablation='baseline', smoke=True, out_dir=str(out), data_path=str(data),
                                                           progress=False), **kw}))


def test_resume_refuses_a_pickle(tmp_path, tmp_path_factory):
    marker = tmp_path / 'code_ran'
    crafted(tmp_path / 'run' / 'checkpoints' / 'last.pt', marker)
    with pytest.raises(ValueError, match='could run code from the file'): training.train(smoke(tmp_path_factory, tmp_path / 'run'))
    assert not marker.exists()


def test_init_from_refuses_a_pickle(tmp_path, tmp_path_factory):
    marker = tmp_path / 'code_ran'
    evil = crafted(tmp_path / 'evil.pt', marker)
    with pytest.raises(ValueError, match='could run code from the file'):
        training.train(smoke(tmp_path_factory, tmp_path / 'run', init_from=str(evil)))
    assert not marker.exists()


def test_depthpose_eval_refuses_a_pickle(tmp_path):
    marker = tmp_path / 'code_ran'
    evil = crafted(tmp_path / 'evil.pt', marker)
    cli = Path(sys.executable).parent / 'depthpose-eval'
    r = subprocess.run([str(cli), '--checkpoint', str(evil), '--dataset', 'synthetic', '--data-path', str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and 'could run code from the file' in r.stderr, r.stderr[-2000:]
    assert not marker.exists()


def test_synthetic_run_never_writes_into_a_kitti_folder(tmp_path, tmp_path_factory):
    from depthpose_nb import fixtures
    import hashlib
    root = tmp_path / 'kitti_odometry'
    fixtures.write_odometry_sequence(root, '09', n_frames=3)
    digest = lambda: {p: hashlib.sha1(p.read_bytes()).hexdigest() for p in sorted(root.rglob('*')) if p.is_file()}
    before = digest()
    cfg = training.validate(dict(ablation='baseline', out_dir=str(tmp_path / 'run'), data_path=str(root), progress=False))
    with pytest.raises(ValueError, match="did you mean dataset='kitti_odom'"): training.train(cfg)
    assert digest() == before


def test_resume_under_other_settings_fails_before_any_work(tmp_path, tmp_path_factory):
    import json
    out = tmp_path / 'run'
    training.train(smoke(tmp_path_factory, out))                                        # a finished baseline run
    before = {n: (out / n).read_text() for n in ('config.json', 'metrics.json')}
    cfg = smoke(tmp_path_factory, out, lr=0.5)
    cfg = training.validate({**training.asdict(cfg), 'ablation': 'full'})
    with pytest.raises(ValueError, match=r"ablation: 'baseline' in the checkpoint, 'full' now; lr: .* new out_dir"):
        training.train(cfg)
    assert {n: (out / n).read_text() for n in before} == before                       # nothing rewritten under the wrong name
    assert json.loads(before['config.json'])['ablation']['name'] == 'baseline'
    again = training.train(smoke(tmp_path_factory, out, progress=True, num_workers=0))   # settings that may differ
    assert again['final'] == json.loads(before['metrics.json'])['final']


def test_out_dir_must_be_a_run_folder(tmp_path, tmp_path_factory):
    mine = tmp_path / 'thesis'; mine.mkdir(); (mine / 'chapter1.tex').write_text('my work')
    with pytest.raises(ValueError, match='is not a run folder'): training.train(smoke(tmp_path_factory, mine))
    assert sorted(p.name for p in mine.iterdir()) == ['chapter1.tex']
    with pytest.raises(ValueError, match='out_dir is empty'): training.train(smoke(tmp_path_factory, ''))


def test_small_ones(tmp_path, tmp_path_factory):
    import json
    # a smoke run of another seed uses the same smoke benchmark (the benchmark is data, not the run's seed)
    training.train(smoke(tmp_path_factory, tmp_path / 's0'), max_steps=1)
    training.train(smoke(tmp_path_factory, tmp_path / 's3', seed=3), max_steps=1)
    # a negative seed names the parameter
    with pytest.raises(ValueError, match='seed must be >= 0'): training.validate(dict(seed=-1))
    # a missing init_from fails before any data is prepared (a new data_path stays empty)
    fresh = tmp_path / 'new_data'
    cfg = training.validate(dict(out_dir=str(tmp_path / 'i'), data_path=str(fresh), init_from=str(tmp_path / 'nope.pt'), progress=False))
    with pytest.raises(FileNotFoundError, match='checkpoint not found'): training.train(cfg)
    assert not fresh.exists()
    # log.jsonl after a resume: each step once (a kill after logging step 3 but before its checkpoint)
    out = tmp_path / 'log_run'
    training.train(smoke(tmp_path_factory, out), max_steps=2)
    with open(out / 'log.jsonl', 'a') as f: f.write(json.dumps(dict(step=3, loss=0.)) + '\n')
    training.train(smoke(tmp_path_factory, out))
    steps = [json.loads(l)['step'] for l in (out / 'log.jsonl').read_text().splitlines()]
    assert steps == sorted(set(steps)) == list(range(1, steps[-1] + 1)), steps


def test_nan_in_calibration_or_poses_is_named(tmp_path):
    from depthpose_nb.data import write_toy_sequence
    from depthpose_nb.data import OdometrySnippets
    write_toy_sequence(tmp_path, '00', n_frames=4)
    calib = tmp_path / 'sequences' / '00' / 'calib.txt'
    good = calib.read_text()
    calib.write_text(good.replace('3.000000000000e+01', 'nan', 1))
    with pytest.raises(ValueError, match=r'calib.txt:1: P0 holds a non-finite number'): OdometrySnippets(tmp_path, ['00'], 12, 32)
    calib.write_text(good)
    poses = tmp_path / 'poses' / '00.txt'
    lines = poses.read_text().splitlines(); lines[2] = lines[2].replace(lines[2].split()[3], 'inf')
    poses.write_text('\n'.join(lines) + '\n')
    with pytest.raises(ValueError, match=r'00.txt:3: a non-finite number'): OdometrySnippets(tmp_path, ['00'], 12, 32)


def test_two_runs_do_not_share_a_folder(tmp_path, tmp_path_factory):
    import json, platform
    out = tmp_path / 'run'; out.mkdir()
    other = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])          # a live run holding the folder
    try:
        (out / 'run.lock').write_text(json.dumps(dict(pid=other.pid, host=platform.node(), started='now')))
        with pytest.raises(RuntimeError, match=f'in use by another run \\(pid {other.pid}'):
            training.train(smoke(tmp_path_factory, out))
        assert sorted(p.name for p in out.iterdir()) == ['run.lock']                        # nothing written
    finally:
        other.kill(); other.wait()
    training.train(smoke(tmp_path_factory, out), max_steps=1)                              # its pid is gone: taken over
    assert not (out / 'run.lock').exists()


def test_checkpoint_writes_are_atomic(tmp_path, monkeypatch):
    "a write cut short (a kill inside torch.save) leaves the previous file, never a truncated one under the final name"
    cfg = training.TrainConfig()
    dn, pn = checkpoint.build_networks(checkpoint.architecture(cfg))
    for name, kw in (('last.pt', dict(optimizers={}, schedulers={})), ('epoch_01.pt', {})):
        path = tmp_path / name
        checkpoint.save_checkpoint(path, cfg, dn, pn, **kw)
        good = path.read_bytes()
        real_save = torch.save
        def cut(obj, f, *a, **k):
            Path(f).write_bytes(b'PK\x03\x04 truncated'); raise KeyboardInterrupt
        monkeypatch.setattr(torch, 'save', cut)
        with pytest.raises(KeyboardInterrupt): checkpoint.save_checkpoint(path, cfg, dn, pn, **kw)
        monkeypatch.setattr(torch, 'save', real_save)
        assert path.read_bytes() == good
        checkpoint.read_checkpoint(path)


def _poison_from(net, call, kind):
    """A forward hook on `net`: from its `call`-th call in training (grad-enabled) on, its output is NaN (`kind='output'`)
    or the gradient flowing back into its output is NaN (`kind='grad'`), as a diverged network or a bad batch gives."""
    calls = [0]
    def hook(module, inputs, out):
        if not torch.is_grad_enabled(): return out
        calls[0] += 1
        if calls[0] < call: return out
        if kind == 'output': return out * float('nan')
        out[0].register_hook(lambda g: g * float('nan')); return out
    net.register_forward_hook(hook)


def _finite_weights(state):
    return all(torch.isfinite(v).all() for n in ('depth_net', 'pose_net') for v in state[n].values() if v.is_floating_point())


@pytest.mark.parametrize('net,kind,culprit', [('pose', 'output', r'non-finite poses T_\{t->s\}'),
                                              ('depth', 'grad', r'non-finite gradient of the depth network')])
def test_divergence_stops_the_run_and_keeps_the_good_checkpoint(tmp_path, tmp_path_factory, monkeypatch, net, kind, culprit):
    "a NaN pose (or gradient) at step 3 stops the run before any sampling or optimiser step, naming step, term and snippets"
    real_build = training.build_models
    def build(cfg, device):
        dn, pn = real_build(cfg, device)
        _poison_from(pn if net == 'pose' else dn, 5 if net == 'pose' else 3, kind)   # pose: 2 calls a step, depth: 1
        return dn, pn
    monkeypatch.setattr(training, 'build_models', build)
    out = tmp_path / 'run'
    cfg = training.validate({**training.asdict(smoke(tmp_path_factory, out)), 'ckpt_every_steps': 2})
    with pytest.raises(FloatingPointError, match=culprit) as e: training.train(cfg)
    msg = str(e.value)
    assert 'at step 3 ' in msg and 'sequence ' in msg and 'frame ' in msg and 'last.pt (step 2)' in msg, msg
    state = checkpoint.read_checkpoint(out / 'checkpoints' / 'last.pt')
    assert state['step'] == 2 and _finite_weights(state)
    monkeypatch.undo()                                                   # the cause gone, the run resumes from step 2
    assert training.train(cfg, max_steps=1)['stopped_at'] == 3


def test_non_finite_weights_are_never_checkpointed_nor_loaded(tmp_path):
    cfg = training.TrainConfig()
    dn, pn = checkpoint.build_networks(checkpoint.architecture(cfg))
    path = tmp_path / 'last.pt'
    checkpoint.save_checkpoint(path, cfg, dn, pn, optimizers={})
    good = path.read_bytes()
    with torch.no_grad(): next(pn.parameters()).view(-1)[0] = float('inf')
    with pytest.raises(FloatingPointError, match=r'not writing .*last.pt: non-finite weights in pose_net\.'):
        checkpoint.save_checkpoint(path, cfg, dn, pn, optimizers={})
    assert path.read_bytes() == good                                      # the previous good file is kept
    state = torch.load(path, weights_only=True)                           # a file damaged by other means
    first = next(k for k, v in state['depth_net'].items() if v.is_floating_point())
    state['depth_net'][first].view(-1)[0] = float('nan')
    torch.save(state, path)
    with pytest.raises(ValueError, match=rf'holds non-finite weights \(depth_net\.{re.escape(first)}'):
        checkpoint.load_checkpoint(path, cfg, *checkpoint.build_networks(checkpoint.architecture(cfg)))


def test_sampling_at_non_finite_coordinates_is_an_error_not_a_crash():
    "CPU grid_sample backward with NaN coordinates and border padding can segfault: sample_image refuses them first"
    from depthpose_nb import geometry
    img = torch.rand(1, 3, 4, 5, requires_grad=True)
    pix = geometry.pixel_grid(4, 5).clone(); pix[0, 0, 1, 2] = float('nan')
    with pytest.raises(FloatingPointError, match=r'non-finite sampling coordinates .*1 of 20 pixels'):
        geometry.sample_image(img, pix)


def test_a_full_disk_is_found_before_training(tmp_path, tmp_path_factory, monkeypatch):
    "not enough free space for the run's checkpoints fails before any work, saying how much is needed and where"
    import shutil
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, 'disk_usage', lambda p: real(p)._replace(free=50_000_000))
    out = tmp_path / 'run'
    with pytest.raises(OSError, match=r'not enough disk space at .* for the checkpoints of this run: .* needed .* 50.0 MB free'):
        training.train(smoke(tmp_path_factory, out))
    assert not out.exists()


def test_a_checkpoint_write_that_fails_says_why_and_keeps_the_previous_file(tmp_path, monkeypatch):
    "a disk that fills during torch.save (torch's 'unexpected pos') is an OSError naming the file; no temp file is left"
    cfg = training.TrainConfig()
    dn, pn = checkpoint.build_networks(checkpoint.architecture(cfg))
    path = tmp_path / 'last.pt'
    checkpoint.save_checkpoint(path, cfg, dn, pn, optimizers={})
    good = path.read_bytes()
    def full(obj, f, *a, **k):
        Path(f).write_bytes(b'PK\x03\x04 partial')
        raise RuntimeError('[enforce fail at inline_container.cc:626] . unexpected pos 1536 vs 1430')
    monkeypatch.setattr(torch, 'save', full)
    with pytest.raises(OSError, match=r'could not write checkpoint .*last.pt .*unexpected pos.* free on its disk; the previous last.pt is kept'):
        checkpoint.save_checkpoint(path, cfg, dn, pn, optimizers={})
    assert path.read_bytes() == good and sorted(p.name for p in tmp_path.iterdir()) == ['last.pt']


def test_an_epoch_file_cut_short_in_training_leaves_no_truncated_file(tmp_path, tmp_path_factory, monkeypatch):
    "a kill while train() writes epoch_NN.pt: no truncated file under that name, and the rerun writes a good one"
    real_save = torch.save
    def cut(obj, f, *a, **k):
        if 'epoch_' in Path(f).name:
            Path(f).write_bytes(b'PK\x03\x04 truncated'); raise KeyboardInterrupt
        return real_save(obj, f, *a, **k)
    monkeypatch.setattr(torch, 'save', cut)
    out = tmp_path / 'run'
    with pytest.raises(KeyboardInterrupt): training.train(smoke(tmp_path_factory, out))
    assert not list((out / 'checkpoints').glob('epoch_*'))
    monkeypatch.undo()
    training.train(smoke(tmp_path_factory, out))
    assert checkpoint.read_checkpoint(out / 'checkpoints' / 'epoch_01.pt')['epoch'] == 1


@pytest.mark.parametrize('seqs', [('9', '10'), ('09', '11')])
def test_a_test_sequence_the_data_lacks_is_named_not_dropped(tmp_path, tmp_path_factory, seqs):
    "A mistyped test sequence (the data has 09 and 10) fails before training, naming it and the ones there are."
    cfg = smoke(tmp_path_factory, tmp_path / 'run', test_sequences=seqs)
    with pytest.raises(ValueError, match=r"test sequence\(s\) .* not in .*: the test sequences there are 09, 10"):
        training.prepare_data(cfg)
    assert sorted(training.prepare_data(smoke(tmp_path_factory, tmp_path / 'run', test_sequences=('10',)))[1]) == ['10']


def test_undecodable_bytes_in_the_log_are_dropped_like_a_cut_line(tmp_path):
    log = tmp_path / 'log.jsonl'
    log.write_bytes(b'{"step": 10, "ph": 0.1}\n\xff\xfe\x00garbage\n{"step": 20, "ph": 0.2}\n{"step": 30, "ph": 0.3}\n')
    training.trim_log(log, 20)
    assert [json.loads(l)['step'] for l in log.read_text().splitlines()] == [10, 20]


def test_a_lock_that_names_no_run_says_so(tmp_path):
    (tmp_path / 'run.lock').write_text('')
    with pytest.raises(RuntimeError, match=r"run\.lock exists but does not say which run holds it"):
        with training.run_lock(tmp_path): pass


def test_a_log_that_is_a_symlink_is_refused_before_training(tmp_path, tmp_path_factory):
    outside = tmp_path / 'elsewhere.txt'; outside.write_text('keep me\n')
    run = tmp_path / 'run'; run.mkdir()
    (run / 'log.jsonl').symlink_to(outside)
    with pytest.raises(ValueError, match=r"log\.jsonl is a symbolic link"):
        training.train(smoke(tmp_path_factory, run))
    assert outside.read_text() == 'keep me\n'


def _signal_inside(monkeypatch, where: str, sig, at_call: int):
    "Patch the step so that its `at_call`-th pass through `where` (forward / backward / optimizer) sends `sig` to this process."
    import os
    calls = dict(n=0)
    def fire():
        calls['n'] += 1
        if calls['n'] == at_call: os.kill(os.getpid(), sig)
    if where == 'forward':
        from depthpose_nb import training_step                # the step looks the terms up in its own module
        real = training_step.compute_terms
        monkeypatch.setattr(training_step, 'compute_terms', lambda *a, **k: (fire(), real(*a, **k))[1])
    elif where == 'backward':
        real = torch.Tensor.backward
        monkeypatch.setattr(torch.Tensor, 'backward', lambda self, *a, **k: (fire(), real(self, *a, **k))[1])
    else:
        real = torch.optim.Adam.step
        monkeypatch.setattr(torch.optim.Adam, 'step', lambda self, *a, **k: (fire(), real(self, *a, **k))[1])


@pytest.mark.parametrize('where,sig', [('forward', 'SIGTERM'), ('backward', 'SIGINT'), ('optimizer', 'SIGTERM')])
def test_a_signal_inside_a_step_stops_at_its_end_and_resumes_bit_exact(tmp_path, tmp_path_factory, monkeypatch, where, sig):
    """SIGINT or SIGTERM at any point of a step: the step completes, last.pt holds that consistent state (weights, BatchNorm
    statistics, the epoch's running means), and the resumed run ends exactly where an uninterrupted one does."""
    import signal
    ref = training.train(smoke(tmp_path_factory, tmp_path / 'ref'))
    _signal_inside(monkeypatch, where, getattr(signal, sig), at_call=4)
    with pytest.raises(training.StoppedBySignal):
        training.train(smoke(tmp_path_factory, tmp_path / 'run'))
    monkeypatch.undo()
    saved = torch.load(tmp_path / 'run' / 'checkpoints' / 'last.pt', weights_only=False)
    assert 0 < saved['step'] < 6 and saved['batch_in_epoch'] == saved['step']
    got = training.train(smoke(tmp_path_factory, tmp_path / 'run'))
    a, b = (torch.load(p / 'checkpoints' / 'last.pt', weights_only=False) for p in (tmp_path / 'ref', tmp_path / 'run'))
    for net in ('depth_net', 'pose_net'):
        assert all(torch.equal(a[net][k], b[net][k]) for k in a[net]), net            # weights and BatchNorm buffers
    assert got['final'] == ref['final']
    mean = lambda h: {k: v for k, v in h['history'][-1]['train'].items() if k != 'seconds'}
    assert mean(got) == mean(ref)                                                      # the epoch's means over all its steps


def test_resuming_with_fewer_epochs_than_trained_is_refused(tmp_path, tmp_path_factory):
    "A run that trained 2 epochs cannot be resumed as a 1-epoch run: its record would say 1 epoch over a 2-epoch history."
    out = tmp_path / 'run'
    cfg = lambda n: training.validate({**training.asdict(smoke(tmp_path_factory, out)), 'epochs': n, 'steps_per_epoch': 2})
    training.train(cfg(2))
    before = (out / 'metrics.json').read_text()
    with pytest.raises(ValueError, match=r"has trained 2 epochs; epochs=1 would end it before"):
        training.train(cfg(1))
    assert (out / 'metrics.json').read_text() == before


def test_a_checkpoint_with_one_flipped_byte_is_refused_with_its_path(tmp_path):
    "torch.load checks no CRC: a bit flipped inside a tensor would load as a slightly different network; the reader refuses it."
    cfg = training.TrainConfig()
    dn, pn = training.build_models(training.validate(dict(height=64, width=64, progress=False)), 'cpu')
    path = tmp_path / 'last.pt'
    checkpoint.save_checkpoint(path, cfg, dn, pn)
    data = bytearray(path.read_bytes())
    k = len(data) // 2                                         # the middle of the file: inside a weight tensor's bytes
    data[k] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))}.*damaged.*CRC"):
        checkpoint.read_checkpoint(path)


# --- depthpose-export: an atomic write, no silent overwrite, one line for every way the output cannot be written ---

@pytest.fixture(scope='module')
def small_checkpoint(tmp_path_factory):
    "A 0-step checkpoint at 64x64 (its config records the size), written once for the export tests."
    cfg = training.validate(dict(height=64, width=64, progress=False))
    dn, pn = checkpoint.build_networks(checkpoint.architecture(cfg))
    return checkpoint.save_checkpoint(tmp_path_factory.mktemp('export_ckpt') / 'last.pt', cfg, dn, pn)


def _cli(main, argv, capsys):
    "Run a console script's `main(argv)` in this process: (exit status, stdout, stderr)."
    try: code = main(argv)
    except SystemExit as e: code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def _one_line_error(code, err, *needles):
    assert code == 2 and err.count('\n') == 1 and err.endswith('\n') and 'Traceback' not in err, (code, err)
    for s in needles: assert s in err, (s, err)


def _export_argv(ckpt, out, *more):
    return ['--checkpoint', str(ckpt), '--format', 'torchscript', '--out', str(out), *more]


def test_export_refuses_to_overwrite_without_force(tmp_path, small_checkpoint, capsys):
    from depthpose_nb import export
    out = tmp_path / 'depth.pt'
    assert _cli(export.main, _export_argv(small_checkpoint, out), capsys)[0] == 0
    out.write_bytes(b'an earlier export'); before = out.read_bytes()
    code, _, err = _cli(export.main, _export_argv(small_checkpoint, out), capsys)
    _one_line_error(code, err, str(out), '--force')
    assert out.read_bytes() == before
    assert _cli(export.main, _export_argv(small_checkpoint, out, '--force'), capsys)[0] == 0
    assert out.read_bytes() != before and sorted(p.name for p in tmp_path.iterdir()) == ['depth.pt']
    torch.jit.load(str(out))


@pytest.mark.parametrize('error', [OSError(28, 'No space left on device'), PermissionError(13, 'Permission denied'),
                                   RuntimeError('[enforce fail at inline_container.cc:626] . unexpected pos 1536 vs 1430')])
def test_a_failed_export_keeps_the_earlier_file_and_leaves_no_temporary(tmp_path, small_checkpoint, capsys, monkeypatch, error):
    "a write that fails half way (a full disk, a permission, torch's 'unexpected pos') keeps the file there, leaves no temp file"
    from depthpose_nb import export
    out = tmp_path / 'depth.pt'
    out.write_bytes(b'an earlier export'); before = out.read_bytes()
    def failing(module, example, fmt, path, *a, **k):
        Path(path).write_bytes(b'PK\x03\x04 partial'); raise error
    monkeypatch.setattr(export, '_save', failing)
    code, _, err = _cli(export.main, _export_argv(small_checkpoint, out, '--force', '--pose'), capsys)
    _one_line_error(code, err, str(out))
    assert out.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ['depth.pt']


def test_export_out_that_is_a_folder_is_one_line(tmp_path, small_checkpoint, capsys):
    from depthpose_nb import export
    folder = tmp_path / 'exports'; folder.mkdir(); (folder / 'keep.txt').write_text('mine')
    code, _, err = _cli(export.main, _export_argv(small_checkpoint, folder, '--force'), capsys)
    _one_line_error(code, err, str(folder), 'is a folder')
    assert sorted(p.name for p in folder.iterdir()) == ['keep.txt']


def test_export_into_a_read_only_folder_is_one_line(tmp_path, small_checkpoint, capsys):
    import os, stat
    from depthpose_nb import export
    ro = tmp_path / 'ro'; ro.mkdir(); ro.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        if os.access(ro, os.W_OK): pytest.skip('chmod does not stop this user from writing (root): see the PermissionError case above')
        code, _, err = _cli(export.main, _export_argv(small_checkpoint, ro / 'depth.pt'), capsys)
        _one_line_error(code, err, str(ro))
        assert not list(ro.iterdir())
    finally: ro.chmod(stat.S_IRWXU)


def test_export_onto_a_full_disk_fails_before_writing(tmp_path, small_checkpoint, capsys, monkeypatch):
    import shutil
    from depthpose_nb import export
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, 'disk_usage', lambda p: real(p)._replace(free=1_000_000))
    out = tmp_path / 'depth.pt'
    code, _, err = _cli(export.main, _export_argv(small_checkpoint, out, '--pose'), capsys)
    _one_line_error(code, err, 'not enough disk space', str(tmp_path), '1.0 MB free')
    assert not list(tmp_path.iterdir())


# --- an image size recorded in a checkpoint (or a run's config.json, or a monodepth2 encoder.pth) is checked on reading ---

BAD_SIDES = [('height', 'abc'), ('width', '640'), ('height', 0), ('width', -64), ('height', 10**9), ('width', 100),
             ('height', 192.5), ('width', True), ('height', [192])]


def _checkpoint_at(path):
    cfg = training.validate(dict(height=64, width=64, progress=False))
    dn, pn = checkpoint.build_networks(checkpoint.architecture(cfg))
    return checkpoint.save_checkpoint(path, cfg, dn, pn)


@pytest.mark.parametrize('field,value', BAD_SIDES)
def test_a_checkpoint_recording_a_bad_image_size_is_refused_by_the_reader(tmp_path, field, value):
    "not a TypeError or cv2.error at the first resize: the reader names the file and the field"
    path = _checkpoint_at(tmp_path / 'last.pt')
    state = torch.load(path, weights_only=True); state['config'][field] = value; torch.save(state, path)
    want = rf"checkpoint {re.escape(str(path))}: .*{field}={re.escape(repr(value))}"
    with pytest.raises(ValueError, match=want): checkpoint.read_checkpoint(path)
    with pytest.raises(ValueError, match=want): checkpoint.load_models(path)


def test_a_run_config_recording_a_bad_image_size_is_refused(tmp_path):
    "a checkpoint without its own config takes RUN/config.json's size: that one is checked too, naming config.json"
    path = _checkpoint_at(tmp_path / 'run' / 'checkpoints' / 'epoch_01.pt')
    state = torch.load(path, weights_only=True); state.pop('config'); torch.save(state, path)
    rec = tmp_path / 'run' / 'config.json'
    rec.write_text(json.dumps(dict(config={**training.asdict(training.TrainConfig()), 'width': 10**9})))
    with pytest.raises(ValueError, match=rf"{re.escape(str(rec))}.*width=1000000000"): checkpoint.load_models(path)


def test_a_monodepth2_folder_recording_a_bad_image_size_is_refused(tmp_path):
    import shutil
    src = Path('/work/shared/fixtures/monodepth2')
    if not src.is_dir(): pytest.skip(f'{src} (a monodepth2 folder of random weights) is not on this machine')
    folder = tmp_path / 'md2'; shutil.copytree(src, folder)
    for value in (10**9, 'abc', -192):
        enc = torch.load(folder / 'encoder.pth', weights_only=True); enc['height'] = value; torch.save(enc, folder / 'encoder.pth')
        with pytest.raises(ValueError, match=rf"{re.escape(str(folder))}.*height={re.escape(repr(value))}"):
            checkpoint.read_checkpoint(folder)



@pytest.mark.parametrize('drop', [('net.3.weight',), ('net.3.weight', 'net.3.bias'), ('net.1.bias',)])
def test_a_monodepth2_pose_file_without_its_decoder_keys_is_named(tmp_path, drop):
    "a pose.pth missing keys of its PoseDecoder: a ValueError naming the file and the keys (it was a bare KeyError)"
    import shutil
    src = Path('/work/shared/fixtures/monodepth2')
    if not src.is_dir(): pytest.skip(f'{src} (a monodepth2 folder of random weights) is not on this machine')
    folder = tmp_path / 'md2'; shutil.copytree(src, folder)
    sd = torch.load(folder / 'pose.pth', weights_only=True)
    for k in drop: del sd[k]
    torch.save(sd, folder / 'pose.pth')
    want = rf"{re.escape(str(folder / 'pose.pth'))} lacks .*{re.escape(', '.join(drop))}.*[Rr]e-save it from monodepth2"
    with pytest.raises(ValueError, match=want): checkpoint.read_checkpoint(folder)
    with pytest.raises(ValueError, match=want): checkpoint.load_models(folder)


def test_image_sides_have_one_upper_bound_in_config_and_predict(tmp_path, capsys):
    "TrainConfig and depthpose-predict refuse a side above networks.MAX_IMAGE_SIDE (predict before loading the checkpoint)"
    import cv2, numpy as np
    from depthpose_nb import networks, predict
    big = networks.MAX_IMAGE_SIDE + 32                                   # a multiple of 32: only the bound is wrong
    assert networks.MAX_IMAGE_SIDE == 8192
    for field in ('height', 'width'):
        with pytest.raises(ValueError, match=rf"{field} {big} .*MAX_IMAGE_SIDE = 8192"): training.validate({field: big})
    assert training.validate(dict(height=8192, width=64)).height == 8192
    img = tmp_path / 'frame.png'; cv2.imwrite(str(img), np.zeros((64, 64, 3), np.uint8))
    for field in ('height', 'width'):
        code, _, err = _cli(predict.main, [str(img), '--checkpoint', str(tmp_path / 'none.pt'), '--out', str(tmp_path / 'o'),
                                           f'--{field}', str(big)], capsys)
        _one_line_error(code, err, f'{field} {big}', 'MAX_IMAGE_SIDE = 8192')
    assert not (tmp_path / 'o').exists()


def test_a_restart_after_a_kill_before_the_first_checkpoint_keeps_no_trace_of_the_killed_attempt(tmp_path, tmp_path_factory):
    "Killed before any last.pt: the rerun starts from scratch, so the killed attempt's log lines and temporary files go."
    cfg = smoke(tmp_path_factory, tmp_path / 'run', log_every=1)
    run = Path(cfg.out_dir); (run / 'checkpoints').mkdir(parents=True)
    (run / 'log.jsonl').write_text(''.join(json.dumps(dict(step=s, epoch=0, loss=9.)) + '\n' for s in (1, 2)))
    (run / 'checkpoints' / 'last.pt.tmp99999').write_bytes(b'\0' * 1000)      # the write the kill cut
    (run / 'metrics.json.tmp99999').write_text('{"hist')
    training.train(cfg, max_steps=3)
    steps = [json.loads(l)['step'] for l in (run / 'log.jsonl').read_text().splitlines()]
    assert steps == [1, 2, 3], steps
    assert all(json.loads(l)['loss'] != 9. for l in (run / 'log.jsonl').read_text().splitlines())
    assert not list(run.rglob('*.tmp*')), list(run.rglob('*.tmp*'))
