#!/usr/bin/env python
"""Render the synthetic driving benchmark of depthpose_nb (the default dataset of the training job).

Procedural street scenes, ray-cast on the CPU (depthpose_nb.synthetic), written in the KITTI odometry layout of
CONTRIBUTING.md under ROOT: sequences/NN/{image_2, depth_2, moving_2}/NNNNNN.png, calib.txt, times.txt,
poses/NN.txt and manifest.json. Training sequences 00..0N, test sequences 09 (static) and 10 (moving cars).
Cached and resumable: only missing frames are rendered; a ROOT rendered with other parameters is an error unless
--overwrite. --dry-run prints the plan and the parameters without rendering. The free disk space is checked before
anything is written; a disk that fills all the same keeps the frames written, for the rerun to finish.

Example: .venv/bin/python data_scripts/make_synthetic.py --root data/synthetic --workers 2
"""
import argparse, json, shutil, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from depthpose_nb import data, download, synthetic as S


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--root', type=Path, default=Path('data/synthetic'), help='output folder (default: data/synthetic)')
    p.add_argument('--height', type=int, default=192, help='image height in pixels (default 192)')
    p.add_argument('--width', type=int, default=640, help='image width in pixels (default 640)')
    p.add_argument('--frames', type=int, default=150, help='frames per training sequence (default 150)')
    p.add_argument('--test-frames', type=int, default=None, help='frames per test sequence (default: --frames)')
    p.add_argument('--train-sequences', type=int, default=8, help='number of training sequences, 1..9 (default 8)')
    p.add_argument('--seed', type=int, default=0, help='benchmark seed (default 0)')
    p.add_argument('--moving-train', choices=['alternate', 'all', 'none'], default='alternate',
                   help='training sequences with moving cars (default: alternate = odd ids)')
    p.add_argument('--workers', type=int, default=2, help='rendering processes (default 2)')
    p.add_argument('--overwrite', action='store_true', help='delete a benchmark rendered with other parameters')
    p.add_argument('--dry-run', action='store_true', help='print the plan and the parameters; render nothing')
    a = p.parse_args(argv)
    kw = dict(height=a.height, width=a.width, n_train=a.train_sequences, frames=a.frames, test_frames=a.test_frames,
              seed=a.seed, moving_train=a.moving_train)
    specs, params = S.benchmark_params(**kw)
    if a.dry_run:
        diff = S.check_manifest(a.root, params)
        state = ('no benchmark there yet' if diff is None else 'a benchmark with these parameters' if not diff
                 else 'a benchmark with OTHER parameters (' + '; '.join(diff) + ') -> error unless --overwrite')
        print(f'Synthetic benchmark plan (dry run: nothing is rendered or written)\nroot: {a.root} ({state})')
        todo = 0
        for s in specs:
            miss = s['frames'] if diff else len(data.missing_frames(a.root / 'sequences' / s['id'], s['frames']))
            todo += miss
            print(f"  sequence {s['id']} ({s['split']}, {'moving cars' if s['moving_cars'] else 'static'}): "
                  f"{s['frames']} frames, {miss} to render, seed {s['seed']}")
        mb = todo * S.frame_bytes(a.height, a.width) / 1e6
        print(f'{todo} frames to render at {a.height}x{a.width}: about {mb:.0f} MB; '
              f'free disk: {shutil.disk_usage(next(q for q in [a.root.absolute(), *a.root.absolute().parents] if q.exists())).free / 1e9:.1f} GB')
        print('parameters (manifest.json "params"):\n' + json.dumps(params, indent=1))
        return 0
    m = S.render_benchmark(a.root, workers=a.workers, overwrite=a.overwrite, **kw)
    print(f"{a.root}: sequences {' '.join(s['id'] + ('*' if s['moving_cars'] else '') for s in m['sequences'])} "
          f"(* = moving cars), {sum(s['frames'] for s in m['sequences'])} frames at {a.height}x{a.width}")
    return 0


if __name__ == '__main__':
    sys.exit(download.run_data_script(main))
