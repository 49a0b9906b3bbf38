#!/usr/bin/env python
"""Prepare KITTI raw for depthpose_nb: the 66 archives of monodepth2's splits/kitti_archives_to_download.txt
(5 calibration zips + 61 synced drives, about 175 GB of PNG), the public split lists (eigen, eigen_zhou, eigen_benchmark)
and the Eigen test ground truth (gt_depths.npz from the Velodyne scans).

Layout written under --out:
  OUT/kitti_raw/DATE/{calib_*.txt, DATE_drive_NNNN_sync/...}   (the root for KittiRawSnippets / export_gt_depths)
  OUT/archives/                                               (downloads; each deleted after extraction unless --keep-archives)
  OUT/splits/{eigen,eigen_zhou,eigen_benchmark}/*_files.txt, OUT/splits/eigen/gt_depths.npz

Idempotent and resumable: an interrupted download resumes from its .part file (HTTP Range), extracted archives are
marked in OUT/kitti_raw/.extracted/ and skipped, the GT export resumes frame by frame. Each archive's SHA-256 is
checked against --sha256 FILE when given, else recorded at its first download in OUT/archives/SHA256SUMS (trusted on
first use, said so) and checked on every later use; URLs must be https (a plain-http --mirror needs --allow-http). --dry-run prints the plan from
the built-in archive list without touching the network; a real run fetches the public list first and reports any
difference from the built-in copy.

Data licence: KITTI is CC BY-NC-SA 3.0 (https://www.cvlibs.net/datasets/kitti/); by downloading you accept its terms.
"""
import argparse, shutil, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from depthpose_nb import download, kitti


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--out', type=Path, default=Path('data/kitti'), help='output folder (default: data/kitti)')
    p.add_argument('--dry-run', action='store_true', help='print the plan (URLs, sizes, disk, state) and exit; no network')
    p.add_argument('--jpeg', action='store_true',
                   help='convert the camera PNGs to JPEG (quality 92, 4:2:0 chroma, as monodepth2) after extraction and '
                        'delete the PNGs. Changes the training inputs and therefore the results; then use img_ext=".jpg"')
    p.add_argument('--jpeg-quality', type=int, default=92)
    p.add_argument('--annotated', action='store_true',
                   help='also fetch data_depth_annotated.zip (14 GB, improved GT) and export eigen_benchmark GT')
    p.add_argument('--keep-archives', action='store_true', help='keep the zips after extraction (doubles the disk need)')
    p.add_argument('--no-gt', action='store_true', help='skip the ground-truth export')
    p.add_argument('--offline-list', action='store_true', help='use the built-in archive list instead of fetching it')
    p.add_argument('--splits-url', default=None,
                   help=f"base URL replacing {download.MONODEPTH2_RAW}splits/ for the split lists")
    p.add_argument('--no-splits', action='store_true', help='do not fetch the split lists (implies --no-gt)')
    p.add_argument('--drives', nargs='*', default=None,
                   help='only these drives/dates (substring match on the URL, e.g. 2011_09_26_drive_0002); calib zips '
                        'of their dates are always included')
    download.add_source_arguments(p, mirror_of=download.KITTI_S3)
    return p.parse_args(argv)


def select(urls, drives):
    if not drives: return urls
    keep = [u for u in urls if any(d in u for d in drives)]
    dates = {u.split('/')[-1][:10] for u in keep}
    return [u for u in urls if u in keep or (u.endswith('_calib.zip') and u.split('/')[-1][:10] in dates)]


def split_plan(args):
    base = args.splits_url or download.MONODEPTH2_RAW + 'splits/'
    return [(base.rstrip('/') + '/' + name, args.out / 'splits' / name, n) for name, n in download.MONODEPTH2_SPLITS.items()]


def mirror(args, urls):
    return [download.mirrored(u, download.KITTI_S3, args.mirror) for u in urls]


def print_plan(args, urls):
    root, arch = args.out / 'kitti_raw', args.out / 'archives'
    print('KITTI raw preparation plan (dry run: nothing is downloaded or written)\n')
    print(f'Archive list: {len(urls)} archives' + (f' selected by --drives from the 66' if args.drives else '')
          + ' of the built-in copy of monodepth2\'s splits/kitti_archives_to_download.txt.')
    print(f'  Without --dry-run the list is fetched from {download.KITTI_ARCHIVE_LIST_URL} when the script runs'
          + (' (disabled by --offline-list)' if args.offline_list else '') + ' and compared with the built-in copy.')
    print(f'Destination: {root}   downloads: {arch}\n')
    for u in urls:
        print(f'  [{download.archive_state(arch / u.split("/")[-1], root)}] {u}')
    need = download.KITTI_RAW_APPROX_BYTES * len([u for u in urls if 'drive' in u]) / 61
    peak = need * (2 if args.keep_archives else 1.1)
    free = shutil.disk_usage(next(p for p in [args.out.absolute(), *args.out.absolute().parents] if p.exists())).free
    print(f'\nSizes: each archive\'s size is read (HTTP HEAD) before its download and checked against the free space;'
          f' the whole list is about {download.format_bytes(download.KITTI_RAW_APPROX_BYTES)} of PNG (monodepth2 README).')
    if args.annotated: peak += download.KITTI_DEPTH_ANNOTATED[1] * (2 if args.keep_archives else 1.1)
    print(f'Disk needed: about {download.format_bytes(peak)} ('
          + ('archives kept' if args.keep_archives else 'extracted data + one archive at a time')
          + (', PNG; --jpeg shrinks the images after each drive' if args.jpeg else '') + f'); '
          f'free at {args.out}: {download.format_bytes(free)}.' + ('  WARNING: not enough free space.' if free < peak else ''))
    if not args.drives: print('  (--drives 2011_09_26_drive_0002 ... prepares a subset.)')
    if args.jpeg:
        print(f'JPEG: camera images converted to JPEG quality {args.jpeg_quality}, 4:2:0 chroma, PNGs deleted '
              f'(about a third of the size); this changes the inputs and the results.')
    print('\nSplit lists (fetched at preparation time, line counts verified):' + (' skipped (--no-splits)' if args.no_splits else ''))
    for url, dest, n in ([] if args.no_splits else split_plan(args)):
        print(f'  [{"exists" if dest.exists() else "missing"}] {url} ({n} lines) -> {dest}')
    gt = args.out / 'splits' / 'eigen' / 'gt_depths.npz'
    if args.drives and not args.no_gt:
        print('\nGround truth: skipped with --drives (the Eigen test split needs 28 drives); run it once all are there.')
    elif not args.no_gt:
        print(f'\nGround truth: {gt} [{"exists" if gt.exists() else "missing"}]: 697 Velodyne depth maps '
              f'(velodyne_x values, pixel = round - 1: the standard export)')
    if args.annotated:
        u, n = download.KITTI_DEPTH_ANNOTATED
        print(f'Annotated GT: [{download.archive_state(arch / u.split("/")[-1], args.out / "data_depth_annotated")}] {u} '
              f'(about {download.format_bytes(n)}), extracted to {args.out / "data_depth_annotated"} -> '
              f'{args.out / "splits" / "eigen_benchmark" / "gt_depths.npz"} (652 maps, uint16 PNG / 256)')


def fetch_list(args):
    builtin = download.kitti_raw_archive_urls()
    if args.offline_list: return builtin
    fetched = download.parse_url_list(download.fetch_text(download.KITTI_ARCHIVE_LIST_URL,
                                                          hint=', or use --offline-list (the built-in copy of the list)'))
    extra, gone = sorted(set(fetched) - set(builtin)), sorted(set(builtin) - set(fetched))
    if extra or gone:
        print(f'The public list differs from the built-in copy: +{len(extra)} / -{len(gone)} archives; using the public one.')
        for u in extra: print('  +', u)
        for u in gone: print('  -', u)
    return fetched


def main(argv=None):
    args = parse_args(argv)
    if args.no_splits: args.no_gt = True
    opts = download.source_options(args)                   # a bad --mirror / --sha256 fails before anything is written
    if args.splits_url: download.check_source_url(args.splits_url, args.allow_http)
    urls = mirror(args, select(download.kitti_raw_archive_urls(), args.drives))
    if args.dry_run: print_plan(args, urls); return 0
    root, arch = args.out / 'kitti_raw', args.out / 'archives'
    urls = mirror(args, select(fetch_list(args), args.drives))
    for i, u in enumerate(urls, 1):
        download.prepare_archive(u, arch, root, keep_archive=args.keep_archives, progress=True,
                                 log=lambda m, i=i: print(f'[{i}/{len(urls)}] {m}'), **opts)
        if args.jpeg and 'drive' in u:
            name = u.split('/')[-1][:-len('.zip')]
            n = download.convert_images_to_jpeg(root / name[:10] / name, quality=args.jpeg_quality)
            if n: print(f'  converted {n} PNGs to JPEG')
    for url, dest, n in ([] if args.no_splits else split_plan(args)):
        download.download_file(url, dest, require_size=False,
                               hint=', or use --splits-url BASE_URL (the lists from elsewhere), or --no-splits (and no GT)')
        got = len(kitti.read_split(dest))
        if got != n:
            dest.unlink()
            raise download.DownloadError(f'{url}: {got} lines, {n} expected; the list changed or the download is broken')
    if args.drives and not args.no_gt:
        print('Ground-truth export skipped with --drives: rerun without --drives (finished archives are skipped).')
    elif not args.no_gt:
        test = args.out / 'splits' / 'eigen' / 'test_files.txt'
        kitti.export_gt_depths(root, test, args.out / 'splits' / 'eigen' / 'gt_depths.npz', verbose=True)
    if args.annotated:
        u = mirror(args, [download.KITTI_DEPTH_ANNOTATED[0]])[0]
        ann = args.out / 'data_depth_annotated'
        download.prepare_archive(u, arch, ann, keep_archive=args.keep_archives, progress=True, **opts)
        bench = args.out / 'splits' / 'eigen_benchmark'
        if not args.no_gt and not args.drives:
            kitti.export_gt_depths(root, bench / 'test_files.txt', bench / 'gt_depths.npz', annotated=True, annotated_root=ann)
    print(f'Done. KITTI raw root: {root}')
    return 0


if __name__ == '__main__':
    sys.exit(download.run_data_script(main))
