"""Training in several processes (torchrun, DDP, gloo on CPU): 2 processes with batch B train as 1 process with batch 2B,
for a joint and an alternating preset (this one also with compiled networks); killing one rank stops the run with a
message; a 2-process checkpoint resumes in 1 process at the same global step."""
import json, os, signal, subprocess, sys, time
from pathlib import Path
import pytest, torch
from depthpose_nb import training
from depthpose_nb.data import write_toy_sequence
from depthpose_nb.checkpoint import read_checkpoint

K = ((86., 0., 47.5), (0., 86., 31.5), (0., 0., 1.))

@pytest.fixture(scope='module')
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp('ddp_data')
    write_toy_sequence(root, '00', n_frames=14, height=64, width=96, K=K)    # 12 snippets: 3 global batches of 4
    write_toy_sequence(root, '09', n_frames=6, height=64, width=96, K=K)
    return root

def settings(data, out, **kw):
    "A tiny deterministic run: no auto-mask noise (automask_warmup_steps), every pixel in Eq. (12)/(13) (lowrank_samples=0)."
    return dict(dict(dataset='kitti_odom', data_path=str(data), train_sequences=('00',), test_sequences=('09',), height=64,
                     width=96, epochs=1, steps_per_epoch=0, warmup_steps=0, automask_warmup_steps=100, lowrank_samples=0,
                     eval_untrained=False, progress=False, tensorboard=False, ckpt_every_steps=0, lr=1e-3, seed=0, log_every=1,
                     out_dir=str(out)), **kw)

def mean_weight_difference(a, b) -> dict:
    "Mean |w_a - w_b| over each network's parameters (BatchNorm statistics excluded) of two checkpoints."
    a, b = read_checkpoint(a), read_checkpoint(b)
    out = {}
    for net in ('depth_net', 'pose_net'):
        d = [(a[net][k] - b[net][k]).abs().flatten() for k in a[net] if a[net][k].is_floating_point() and 'running' not in k]
        out[net] = float(torch.cat(d).mean())
    return out

@pytest.mark.parametrize('ablation,steps', [('baseline', 2), ('full', 3)])     # joint; alternating: depth, pose, depth
def test_two_processes_train_as_one_with_the_global_batch(data, tmp_path, ablation, steps):
    runs = dict(one=dict(batch_size=4), two=dict(batch_size=2, nproc=2),
                floor=dict(batch_size=4, channels_last=False),          # the same run, another summation order
                no_sync=dict(batch_size=2, nproc=2, sync_bn=False))      # per-process BatchNorm: another function
    if ablation == 'full':                      # compiled networks under DDP (aot_eager: eager's kernels, seconds to trace)
        runs['two_compiled'] = dict(batch_size=2, nproc=2, compile='aot_eager')
    for name, kw in runs.items():
        res = training.train(settings(data, tmp_path / name, ablation=ablation, **kw), max_steps=steps)
        assert res['stopped_at'] == steps
    last = lambda n: tmp_path / n / 'checkpoints' / 'last.pt'
    floor, two, no_sync = (mean_weight_difference(last('one'), last(n)) for n in ('floor', 'two', 'no_sync'))
    compiled = mean_weight_difference(last('one'), last('two_compiled')) if 'two_compiled' in runs else two
    for net in floor:
        # Adam turns float rounding in near-zero gradients into full steps, so "equal to float tolerance" means: about as far
        # from the 1-process run as the same 1-process run computed in another memory layout (other summation orders) is
        assert 0 < two[net] <= 10 * floor[net], (net, two, floor)
        assert 0 < compiled[net] <= 10 * floor[net], (net, compiled, floor)
    assert no_sync['depth_net'] > 10 * max(floor['depth_net'], two['depth_net']), (no_sync, two, floor)   # can fail
    rec = json.loads((tmp_path / 'two' / 'config.json').read_text())['processes']
    assert (rec['world_size'], rec['global_batch'], rec['backend']) == (2, 4, 'gloo'), rec
    log = [json.loads(l) for l in (tmp_path / 'two' / 'log.jsonl').read_text().splitlines()]
    assert [r['trained'] for r in log] == (['depth+pose'] * steps if ablation == 'baseline' else ['depth', 'pose', 'depth'])
    one = [json.loads(l) for l in (tmp_path / 'one' / 'log.jsonl').read_text().splitlines()]
    assert abs(log[0]['loss'] - one[0]['loss']) < 1e-5 * abs(one[0]['loss'])    # rank 0 logs the global batch's loss

def worker_pids(config: Path) -> dict:
    "{RANK: pid} of the processes whose command line names `config` and whose environment has a RANK (torchrun's workers)."
    pids = {}
    for p in Path('/proc').iterdir():
        if not p.name.isdigit(): continue
        try:
            cmd = (p / 'cmdline').read_bytes().split(b'\0')
            env = dict(kv.split(b'=', 1) for kv in (p / 'environ').read_bytes().split(b'\0') if b'=' in kv)
        except OSError: continue
        if str(config).encode() in cmd and b'RANK' in env: pids[int(env[b'RANK'])] = int(p.name)
    return pids

def test_killing_one_rank_stops_the_run_with_a_message(data, tmp_path, venv_bin):
    out = tmp_path / 'killed'
    args = [str(venv_bin / 'depthpose-train'), '-p', 'nproc', '2', '-p', 'batch_size', '2', '-p', 'log_every', '1',
            '-p', 'epochs', '50']
    for k, v in settings(data, out).items():
        if k not in ('epochs',): args += ['-p', k, json.dumps(v) if not isinstance(v, str) else v]
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        t0 = time.time()
        while not ((out / 'log.jsonl').exists() and (out / 'log.jsonl').read_text().strip()):
            assert p.poll() is None and time.time() - t0 < 120, 'the run ended or never trained a step'
            time.sleep(0.5)
        pids = worker_pids(out / 'launch.json')
        assert sorted(pids) == [0, 1], pids
        os.kill(pids[1], signal.SIGKILL); t_kill = time.time()
        text, _ = p.communicate(timeout=120)
    finally:
        if p.poll() is None: p.kill()
    assert p.returncode == 1 and time.time() - t_kill < 60, (p.returncode, text[-2000:])      # stopped, no hang
    assert 'depthpose-train: error: the 2-process run' in text and 'rank' in text and 'SIGKILL' in text, text[-3000:]
    assert 'run again with the same out_dir' in text
    assert not worker_pids(out / 'launch.json')                                              # rank 0 is gone too

def test_a_two_process_checkpoint_resumes_in_one_process(data, tmp_path):
    out = tmp_path / 'run'
    kw = dict(epochs=2, num_scales=2)            # num_scales < 4: DDP is told the unused heads get no gradient
    res = training.train(settings(data, out, batch_size=2, nproc=2, **kw), max_steps=2)          # global batch 4
    assert res['stopped_at'] == 2
    st = read_checkpoint(out / 'checkpoints' / 'last.pt')
    assert (st['step'], st['batch_in_epoch'], st['global_batch'], st['world_size']) == (2, 2, 4, 2)
    res = training.train(settings(data, out, batch_size=2, **kw))                                 # 1 process, batch 2
    # 2 global batches of 4 trained in epoch 1 -> skip 4 batches of 2, 2 left (steps 3-4); epoch 2: 6 batches (steps 5-10)
    steps = [json.loads(l)['step'] for l in (out / 'log.jsonl').read_text().splitlines()]
    assert steps == list(range(1, 11)), steps
    assert [h['step'] for h in res['history']] == [4, 10], res['history']
    assert json.loads((out / 'config.json').read_text())['processes']['world_size'] == 1
    assert res['final']['mean']['abs_rel'] > 0
