#!/usr/bin/env python
"""Prepare Cityscapes sequences for depthpose_nb pre-training (CityscapesSequences).

Cityscapes needs a login: register at https://www.cityscapes-dataset.com/ , accept the licence, and download by hand
(or with their csDownload tool) from https://www.cityscapes-dataset.com/downloads/ :
  leftImg8bit_sequence_trainvaltest.zip  (about 324 GB: 30-frame snippets, 2048x1024)
  camera_trainvaltest.zip                (about 2 MB: intrinsics fx, fy, u0, v0 per snippet)
then pass the files with --archive. The script verifies each zip (CRC of every member; its SHA-256 is checked against
--sha256 FILE, else recorded in OUT/SHA256SUMS at its first use once it verified, and checked on later uses; a corrupt
zip records nothing), checks the disk space for its exact uncompressed size, extracts it into --out (marking it done
in OUT/.extracted/, so reruns skip it) and checks the layout OUT/leftImg8bit_sequence/SPLIT/CITY/...,
OUT/camera/SPLIT/CITY/.... It never downloads anything.
"""
import argparse, shutil, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from depthpose_nb import cityscapes, download


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=Path('data/cityscapes'), help='output folder (the CityscapesSequences root)')
    p.add_argument('--archive', type=Path, action='append', default=[], help='a downloaded Cityscapes zip (repeatable)')
    p.add_argument('--dry-run', action='store_true', help='print the plan (archives, sizes, disk, state) and exit')
    p.add_argument('--keep-archives', action='store_true', help='kept anyway: the archives are the user\'s own files')
    download.add_source_arguments(p, downloads=False)
    args = p.parse_args(argv)
    opts = download.source_options(args)
    given = {a.name: a for a in args.archive}
    if args.dry_run:
        print('Cityscapes preparation plan (dry run: nothing is extracted or written)\n')
        print('Cityscapes requires a login (https://www.cityscapes-dataset.com/downloads/): download the archives yourself'
              ' and pass them with --archive.')
        need = 0
        for name, size in download.CITYSCAPES_ARCHIVES.items():
            a = given.get(name)
            print(f'  {name} (about {download.format_bytes(size)}): ' + (f'given: {a}' if a else 'not given'))
        for name, a in given.items():
            if not a.is_file(): print(f'  {a}: MISSING'); continue
            try: n = download.archive_members_size(a)
            except Exception as e: print(f'  {a}: unreadable ({e})'); continue
            need += n
            print(f'  [{download.archive_state(a, args.out)}] {a}: {download.format_bytes(a.stat().st_size)}, '
                  f'{download.format_bytes(n)} uncompressed')
        free = shutil.disk_usage(next(q for q in [args.out.absolute(), *args.out.absolute().parents] if q.exists())).free
        if not given: need = sum(download.CITYSCAPES_ARCHIVES.values())
        print(f'\nDisk needed at {args.out}: {download.format_bytes(need)} ' + ('(exact uncompressed size of the given archives)'
              if given else '(about: the archives\' sizes; exact once they are given)') + f'; free: {download.format_bytes(free)}.'
              + ('  WARNING: not enough free space.' if free < need else ''))
        print(f'Result: {args.out}/leftImg8bit_sequence/SPLIT/CITY/..., {args.out}/camera/SPLIT/CITY/... '
              f'(read by depthpose_nb.cityscapes.CityscapesSequences).')
        return 0
    if not args.archive: raise ValueError('no archive given: pass the downloaded archives with --archive (see --help)')
    for a in args.archive:
        if not a.is_file(): raise FileNotFoundError(f'archive not found: {a} (check the path given to --archive)')
        if download.archive_state(a, args.out) == 'extracted': print(f'{a.name}: already extracted'); continue
        download.check_archive(a, args.out / download.SHA256_MANIFEST, opts['known_sha256'], quarantine=False)
        download.check_disk_space(args.out, download.archive_members_size(a))
        print(f'{a.name}: extracting'); download.extract_archive(a, args.out)
    for split in ('train', 'val', 'test'):
        if (args.out / 'leftImg8bit_sequence' / split).is_dir():
            print(f'{split}: {len(cityscapes.cityscapes_frames(args.out, split))} snippets')
    return 0


if __name__ == '__main__':
    sys.exit(download.run_data_script(main))
