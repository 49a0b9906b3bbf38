#!/usr/bin/env python
"""Prepare the KITTI odometry benchmark for depthpose_nb: colour images (data_odometry_color.zip, about 65 GB),
calibration (data_odometry_calib.zip) and ground-truth poses of sequences 00-10 (data_odometry_poses.zip).

The archives unpack into OUT/dataset/sequences/NN/{image_2,image_3,calib.txt,times.txt} and OUT/dataset/poses/NN.txt:
the layout of CONTRIBUTING.md, read by depthpose_nb.data.OdometrySnippets(OUT/dataset, ['09', '10'], ...).
Resumable (HTTP Range on a .part file), verified (size, SHA-256: --sha256 FILE, else recorded at first download in
OUT/archives/SHA256SUMS and checked later; zip CRC), idempotent (extracted archives are marked in
OUT/.extracted/). --dry-run prints the plan without network. Peak disk: archive + extracted data (about 130 GB for the
colour zip); each archive is deleted after its extraction unless --keep-archives.

Data licence: KITTI is CC BY-NC-SA 3.0 (https://www.cvlibs.net/datasets/kitti/eval_odometry.php).
"""
import argparse, shutil, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from depthpose_nb import download, kitti


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=Path('data/kitti_odometry'), help='output folder')
    p.add_argument('--dry-run', action='store_true', help='print the plan (URLs, sizes, disk, state) and exit; no network')
    p.add_argument('--keep-archives', action='store_true', help='keep the zips after extraction')
    p.add_argument('--sequences', nargs='*', default=list(kitti.KITTI_ODOMETRY_FRAMES), help='sequences to verify (00-10)')
    download.add_source_arguments(p, mirror_of=download.KITTI_S3)
    args = p.parse_args(argv)
    opts = download.source_options(args)                   # a bad --mirror / --sha256 fails before anything is written
    arch = args.out / 'archives'
    archives = [(download.mirrored(u, download.KITTI_S3, args.mirror), n) for u, n in download.KITTI_ODOMETRY_ARCHIVES]
    if args.dry_run:
        print('KITTI odometry preparation plan (dry run: nothing is downloaded or written)\n')
        for url, size in archives:
            print(f'  [{download.archive_state(arch / url.split("/")[-1], args.out)}] {url} (about {download.format_bytes(size)})')
        total = sum(s for _, s in download.KITTI_ODOMETRY_ARCHIVES)
        free = shutil.disk_usage(next(q for q in [args.out.absolute(), *args.out.absolute().parents] if q.exists())).free
        print(f'\nExact sizes are read (HTTP HEAD) before each download. Disk needed: about {download.format_bytes(2 * total)} '
              f'at the peak (archive + extracted), {download.format_bytes(total * (2 if args.keep_archives else 1))} after; '
              f'free at {args.out}: {download.format_bytes(free)}.' + ('  WARNING: not enough free space.' if free < 2 * total else ''))
        print(f'Result: {args.out / "dataset"} (sequences/NN, poses/NN.txt), checked for sequences {" ".join(args.sequences)} '
              f'with the published frame counts.')
        return 0
    for url, _ in archives:
        download.prepare_archive(url, arch, args.out, keep_archive=args.keep_archives, progress=True, **opts)
    counts = kitti.check_odometry_root(args.out / 'dataset', args.sequences)
    print('Done:', ', '.join(f'{s}: {n} frames' for s, n in counts.items()), f'under {args.out / "dataset"}')
    return 0


if __name__ == '__main__':
    sys.exit(download.run_data_script(main))
