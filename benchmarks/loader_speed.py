"""Training samples per second that the data loaders deliver, per worker process: KITTI raw (PNG and JPEG, the on-disk
layout and the full 1242x375 size of its images) and the embedded synthetic benchmark, resized to --width x --height with
the training augmentation (colour jitter, flip), against what a GPU step needs.

    .venv/bin/python benchmarks/loader_speed.py --width 640 --height 192 --workers 0 1 2 --samples 96 --out results/benchmarks/loader_speed.json

The KITTI drive is written by `fixtures.write_raw_drive` (the layout `kitti.KittiRawSnippets` reads) with photographic
content, so that PNG and JPEG decoding costs what real frames cost: each frame is a 1242x375 crop, moving 6 pixels per
frame, of a mosaic of scikit-image's photographs; JPEG at quality 92 (the usual KITTI-to-JPEG conversion). A sample is one
snippet of 3 frames (0, -1, 1). Each loader runs through `torch.utils.data.DataLoader` (batch 4, the training batch) with
0 workers (the main process) and with N worker processes; samples/s per worker = samples/s / max(workers, 1). What a GPU
needs: monodepth2's published schedule (20 epochs of the 39,810 Eigen-Zhou snippets at batch 12 in ~12 h on one older GPU)
is 39,810 * 20 / 43,200 s ~ 18 samples/s; a current GPU runs the same step several times faster (--gpu-samples-per-s, the
need to compare with; its default 150 is ~8x that schedule), shared by the cores of a GPU machine (--cores, 16).
"""
import argparse, json, tempfile
from pathlib import Path
import numpy as np
import torch
import skimage.data

from depthpose_nb import fixtures, kitti, training
from depthpose_nb.data import OdometrySnippets
from depthpose_nb.measure import this_command, rate, loader_markdown


def mosaic(h=375, w=1242 + 6 * 40) -> np.ndarray:
    "An (h, w, 3) uint8 mosaic of scikit-image's photographs (each resized to h x h/..., side by side)."
    import cv2
    imgs = [skimage.data.astronaut(), skimage.data.coffee(), skimage.data.chelsea(), skimage.data.rocket(),
            np.dstack([skimage.data.brick()] * 3), np.dstack([skimage.data.grass()] * 3), np.dstack([skimage.data.gravel()] * 3)]
    tiles, width = [], 0
    while width < w:
        im = imgs[len(tiles) % len(imgs)]
        tw = int(im.shape[1] * h / im.shape[0]); tiles.append(cv2.resize(im, (tw, h), interpolation=cv2.INTER_AREA)); width += tw
    return np.concatenate(tiles, 1)[:, :w]


def kitti_drive(root: Path, ext: str, n_frames: int) -> list:
    "Write one drive at KITTI's size with `ext` images; returns its split entries (every frame with both neighbours)."
    m = mosaic()
    fixtures.write_raw_drive(root, n_frames=n_frames, width=1242, height=375, img_ext=ext,
                             image_fn=lambda i, c: np.ascontiguousarray(m[:, 6 * i + (3 if c == 3 else 0):][:, :1242]))
    return [('2011_09_26/2011_09_26_drive_0001_sync', i, 'l') for i in range(1, n_frames - 1)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--height', type=int, default=192); ap.add_argument('--width', type=int, default=640)
    ap.add_argument('--workers', type=int, nargs='+', default=[0, 1, 2]); ap.add_argument('--samples', type=int, default=96)
    ap.add_argument('--frames', type=int, default=30, help='frames of the KITTI drive written')
    ap.add_argument('--gpu-samples-per-s', type=float, default=150.); ap.add_argument('--cores', type=int, default=16)
    ap.add_argument('--data-path', default='data/synthetic'); ap.add_argument('--out', default='runs/bench/loader_speed.json')
    a = ap.parse_args(argv)
    torch.set_num_threads(1)                        # the loader's own work, as in a worker process
    rows = []
    with tempfile.TemporaryDirectory(prefix='loader_speed_') as tmp:
        for ext in ('.png', '.jpg'):
            root = Path(tmp) / ext[1:]
            entries = kitti_drive(root, ext, a.frames)
            ds = kitti.KittiRawSnippets(root, entries, a.height, a.width, augment=True, img_ext=ext, seed=0)
            for w in a.workers:
                r = rate(ds, w, a.samples); rows.append(dict(loader=f'KITTI raw {ext[1:].upper()} 1242x375', workers=w, samples_per_s=r))
                print(rows[-1], flush=True)
        cfg = training.validate(dict(height=a.height, width=a.width, data_path=a.data_path, progress=False))
        training.prepare_data(cfg)
        ds = OdometrySnippets(Path(a.data_path), ['00', '01'], a.height, a.width, augment=True, seed=0)
        for w in a.workers:
            r = rate(ds, w, a.samples); rows.append(dict(loader='synthetic benchmark PNG 640x192', workers=w, samples_per_s=r))
            print(rows[-1], flush=True)
    for r in rows: r['per_worker'] = r['samples_per_s'] / max(r['workers'], 1)
    need = a.gpu_samples_per_s / a.cores
    res = dict(settings=vars(a), command=this_command('benchmarks/loader_speed.py'), rows=rows, need_per_core=need)
    out = Path(a.out); out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + '\n'); out.with_suffix('.md').write_text(loader_markdown(res))
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == '__main__':
    main()
