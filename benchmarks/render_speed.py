#!/usr/bin/env python
"""Rendering speed of the synthetic driving benchmark (depthpose_nb.synthetic).

Renders frames of one street with moving cars at HEIGHT x WIDTH and prints one JSON line with frames/s:
single process (render only), and `--workers` processes (render only, and render + PNG writing).
Run: .venv/bin/python benchmarks/render_speed.py --workers 2
"""
import os
for _v in ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS'): os.environ.setdefault(_v, '1')
import argparse, json, tempfile, time
import concurrent.futures as cf, multiprocessing as mp


def _task(args):
    from depthpose_nb import data, synthetic as syn
    from depthpose_nb.synthetic import benchmark
    spec, cfg, H, W, frames, out = args
    scene = benchmark._SCENES.get('bench') or benchmark._SCENES.setdefault('bench', syn.build_sequence(cfg, spec))
    K = syn.kitti_K(H, W)
    for i in frames:
        rgb, depth, moving = syn.render_frame(scene, scene.traj.poses[i], K, H, W, t=i)
        if out: data.write_frame(out, i, rgb, depth, moving)
    return len(frames)


def _parallel(workers, spec, cfg, H, W, frames, out):
    from depthpose_nb.synthetic import benchmark
    chunks = [frames[i::workers] for i in range(workers)]
    with cf.ProcessPoolExecutor(workers, mp_context=mp.get_context('fork'), initializer=benchmark._worker_init) as ex:
        list(ex.map(_task, [(spec, cfg, H, W, frames[:2], None)] * workers))       # warm-up: scene + atlas
        t = time.perf_counter()
        n = sum(ex.map(_task, [(spec, cfg, H, W, c, out) for c in chunks]))
        return n / (time.perf_counter() - t)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--height', type=int, default=192)
    p.add_argument('--width', type=int, default=640)
    p.add_argument('--frames', type=int, default=40, help='frames rendered per measurement')
    p.add_argument('--workers', type=int, default=2, help='worker processes (one thread each)')
    p.add_argument('--seed', type=int, default=0)
    a = p.parse_args(argv)
    from depthpose_nb import synthetic as syn
    syn.fast_malloc()
    cfg = syn.SceneConfig()
    spec = dict(id='01', split='train', frames=a.frames, moving_cars=True, seed=[a.seed, 0, 1])
    scene = syn.build_sequence(cfg, spec)
    K = syn.kitti_K(a.height, a.width)
    syn.render_frame(scene, scene.traj.poses[0], K, a.height, a.width)            # warm-up
    t, c = time.perf_counter(), time.process_time()
    for i in range(a.frames): syn.render_frame(scene, scene.traj.poses[i], K, a.height, a.width, t=i)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    frames = list(range(a.frames))
    res = dict(height=a.height, width=a.width, frames=a.frames, workers=a.workers,
               fps_1proc=round(a.frames / wall, 2), cpu_ms_per_frame=round(1e3 * cpu / a.frames, 1),
               fps_workers=round(_parallel(a.workers, spec, cfg, a.height, a.width, frames, None), 2))
    with tempfile.TemporaryDirectory() as d:
        res['fps_workers_with_png'] = round(_parallel(a.workers, spec, cfg, a.height, a.width, frames, d), 2)
    res['load_avg_1min'] = round(os.getloadavg()[0], 2)
    res['cpu_count'] = os.cpu_count()
    print(json.dumps(res))
    return res


if __name__ == '__main__':
    main()
