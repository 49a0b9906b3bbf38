#!/usr/bin/env python
"""Prepare the Make3D test set for depthpose_nb (cross-dataset depth evaluation): the 134 test images
(Test134.tar.gz, about 190 MB) and their laser depth grids (Test134Depth.tar.gz, about 22 MB, Gridlaserdata/*.mat)
from Saxena et al.'s page (make3d.cs.cornell.edu/data.html).

Fetched from the https address of the host the page links over http (its http address: --mirror
http://www.cs.cornell.edu/~asaxena/learningdepth --allow-http, best with --sha256 FILE). Extracted into --out; resumable
(HTTP Range on a .part file), verified (size, SHA-256: --sha256 FILE, else recorded at first download in
OUT/archives/SHA256SUMS and checked later; every tar member read), idempotent (extracted archives are marked in
OUT/.extracted/). Afterwards the image/depth pairs are checked (134 expected).
--dry-run prints the plan without network.
"""
import argparse, shutil, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from depthpose_nb import download, make3d


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=Path('data/make3d'), help='output folder')
    p.add_argument('--dry-run', action='store_true', help='print the plan (URLs, sizes, disk, state) and exit; no network')
    p.add_argument('--keep-archives', action='store_true', help='keep the tar.gz files after extraction')
    download.add_source_arguments(p, mirror_of=download.MAKE3D_BASE)
    args = p.parse_args(argv)
    opts = download.source_options(args)                   # a bad --mirror / --sha256 fails before anything is written
    arch = args.out / 'archives'
    archives = [(download.mirrored(u, download.MAKE3D_BASE, args.mirror), n) for u, n in download.MAKE3D_ARCHIVES]
    if args.dry_run:
        print('Make3D preparation plan (dry run: nothing is downloaded or written)\n')
        for url, size in archives:
            print(f'  [{download.archive_state(arch / url.split("/")[-1], args.out)}] {url} (about {download.format_bytes(size)})')
        free = shutil.disk_usage(next(q for q in [args.out.absolute(), *args.out.absolute().parents] if q.exists())).free
        print(f'\nExact sizes are read (HTTP HEAD) before each download. Disk needed: about 0.5 GB; '
              f'free at {args.out}: {download.format_bytes(free)}.')
        return 0
    for url, _ in archives:
        download.prepare_archive(url, arch, args.out, keep_archive=args.keep_archives, estimate_extracted=3 * 190e6,
                                 progress=True, **opts)
    pairs = make3d.make3d_pairs(args.out)
    print(f'{len(pairs)} image/depth pairs under {args.out}' + ('' if len(pairs) == 134 else ' (134 expected!)'))
    return 0


if __name__ == '__main__':
    sys.exit(download.run_data_script(main))
