"""Fixture tests of depthpose_nb.kitti (real on-disk formats, built in tmp_path) and of the data scripts.

The notebook nbs/17_kitti.ipynb has the detailed tests next to each function; this file checks the same facts through
the public API from outside the notebook, plus an offline end-to-end run of data_scripts/prepare_kitti_raw.py against
a local HTTP server standing in for the KITTI mirror.
"""
import hashlib, io, json, subprocess, sys, threading, zipfile
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from depthpose_nb import cityscapes, download, fixtures, kitti, make3d

ROOT = Path(__file__).resolve().parents[1]
DATE, W0, H0 = '2011_09_26', 120, 36


@pytest.fixture
def raw(tmp_path):
    "A KITTI raw root with one date and drive 0002: 4 frames, frame i sees a wall at x_velo = 8 + i m."
    root = tmp_path / 'kitti_raw'
    cal = fixtures.write_raw_calib(root / DATE, W0, H0)
    uu, vv = np.meshgrid(np.arange(1, W0, 4.0), np.arange(1, H0, 4.0))
    scans = [fixtures.points_for_pixels(cal, uu, vv, velo_x=8.0 + i) for i in range(4)]
    fixtures.write_raw_drive(root, DATE, 2, n_frames=4, width=W0, height=H0, scans=scans, speeds=[4, 0.3, 5, 6])
    return root, cal, uu, vv


def test_gt_export_equals_known_wall(raw, tmp_path):
    root, cal, uu, vv = raw
    entries = [(f'{DATE}/{DATE}_drive_0002_sync', i, 'l') for i in (2, 0)]
    out = kitti.export_gt_depths(root, entries, tmp_path / 'gt_depths.npz')
    gts = kitti.load_gt_depths(out)
    rows, cols = vv.astype(int).ravel() - 1, uu.astype(int).ravel() - 1      # standard export: round - 1
    for gt, wall in zip(gts, (10.0, 8.0)):
        assert gt.shape == (H0, W0) and gt.dtype == np.float32
        nz = np.nonzero(gt)
        assert np.array_equal(nz[0], rows) and np.array_equal(nz[1], cols)
        np.testing.assert_allclose(gt[rows, cols], wall, atol=1e-5)


def test_camera_z_and_offset_zero():
    import tempfile
    cal = fixtures.write_raw_calib(Path(tempfile.mkdtemp()) / DATE, 96, 32)
    u, v, z = np.array([10., 50, 80]), np.array([5., 20, 30]), np.array([3., 17, 44])
    d = kitti.velodyne_to_depth(fixtures.points_for_pixels(cal, u, v, depth=z), cal, value='camera_z', pixel_offset=0)
    np.testing.assert_allclose(d[v.astype(int), u.astype(int)], z, rtol=1e-5)
    assert (d > 0).sum() == 3


def test_bad_inputs_name_the_file(raw, tmp_path):
    root, *_ = raw
    scan = root / DATE / f'{DATE}_drive_0002_sync' / 'velodyne_points' / 'data' / '0000000001.bin'
    scan.write_bytes(scan.read_bytes()[:-3])
    with pytest.raises(ValueError, match='0000000001.bin'): kitti.read_velodyne_bin(scan)
    (root / DATE / 'calib_velo_to_cam.txt').unlink()
    with pytest.raises(FileNotFoundError, match='calib_velo_to_cam.txt'): kitti.read_raw_calib(root / DATE)
    split = tmp_path / 'split.txt'
    split.write_text(f'{DATE}/{DATE}_drive_0002_sync 9 l\n')
    with pytest.raises(FileNotFoundError, match='0000000009.png'): kitti.check_split(root, split)
    with pytest.raises(FileNotFoundError, match='does not match this root'): kitti.check_split(tmp_path, split)
    split.write_text('09 0 l\n')
    with pytest.raises(ValueError, match='split.txt:1'): kitti.read_split(split)


def test_raw_snippets_items_and_intrinsics(raw):
    root, cal, *_ = raw
    folder = f'{DATE}/{DATE}_drive_0002_sync'
    ds = kitti.KittiRawSnippets(root, [(folder, 1, 'l'), (folder, 2, 'r')], height=16, width=48)
    it = ds[1]
    assert it['images'].shape == (3, 3, 16, 48) and 'depth_gt' not in it
    torch.testing.assert_close(it['images'][:, 1].mean((1, 2)), torch.tensor([40., 20., 60.]) / 255)  # frames 2, 1, 3
    P = cal['P_rect_03']; sx, sy = 48 / W0, 16 / H0
    K_hand = torch.tensor([[sx * P[0, 0], 0, sx * (P[0, 2] + 0.5) - 0.5], [0, sy * P[1, 1], sy * (P[1, 2] + 0.5) - 0.5],
                           [0, 0, 1]], dtype=torch.float32)
    torch.testing.assert_close(it['K'], K_hand)


def test_static_frames(raw):
    root, *_ = raw
    folder = f'{DATE}/{DATE}_drive_0002_sync'
    np.testing.assert_allclose(kitti.oxts_speeds(root / folder), [4, 0.3, 5, 6])
    assert kitti.drive_entries(root, folder, min_speed=1.0) == [(folder, 2, 'l')]        # 1 is static, 0 / 3 lack neighbours


def test_odometry_layout_via_OdometrySnippets(tmp_path):
    from depthpose_nb.data import OdometrySnippets
    Tw = fixtures.write_odometry_sequence(tmp_path / 'dataset', '10', n_frames=4, width=W0, height=H0)
    assert kitti.check_odometry_root(tmp_path / 'dataset', ['10'], expect_published=False) == {'10': 4}
    it = OdometrySnippets(tmp_path / 'dataset', ['10'], height=16, width=48)[0]
    T_c = np.eye(4); T_c[:3, 3] = (0.0622, 0.0003, 0.002746)
    np.testing.assert_allclose(it['poses_gt'][2].double().numpy(), T_c @ np.linalg.inv(Tw[2]) @ Tw[1] @ np.linalg.inv(T_c),
                               atol=1e-5)


def test_cityscapes(tmp_path):
    for fr in range(3):
        img = fixtures.default_fixture_image(fr, 0, 32, 64); img[24:] = (255, 0, 0)
        fixtures.write_image(tmp_path / 'leftImg8bit_sequence' / 'val' / 'bonn' / f'bonn_000042_{fr:06d}_leftImg8bit.png', img)
    cam = tmp_path / 'camera' / 'val' / 'bonn' / 'bonn_000042_000019_camera.json'; cam.parent.mkdir(parents=True)
    cam.write_text(json.dumps({'intrinsic': {'fx': 60.0, 'fy': 61.0, 'u0': 31.5, 'v0': 15.5}}))
    ds = cityscapes.CityscapesSequences(tmp_path, 'val', height=12, width=40, frame_gap=1)
    assert len(ds) == 1
    it = ds[0]
    g = it['images'][:, 1]
    torch.testing.assert_close(g.amin((1, 2)), g.amax((1, 2)))                        # bonnet rows cropped
    torch.testing.assert_close(it['K'][1, 2], torch.tensor(0.5 * 16.0 - 0.5))          # sy = 12/24, cy' = sy(cy+.5)-.5


def test_make3d(tmp_path):
    scipy_io = pytest.importorskip('scipy.io')
    grid = np.zeros((55, 305, 4)); grid[..., 3] = 20.0; grid[17:38, :, 3] = 10.0
    (tmp_path / 'Gridlaserdata').mkdir(); (tmp_path / 'Test134').mkdir()
    scipy_io.savemat(tmp_path / 'Gridlaserdata' / 'depth_sph_corr-x.mat', {'Position3DGrid': grid})
    cv2.imwrite(str(tmp_path / 'Test134' / 'img-x.jpg'), np.zeros((2272, 1704, 3), np.uint8))
    (stem, img, mat), = make3d.make3d_pairs(tmp_path)
    assert make3d.read_make3d_image(img).shape == (852, 1704, 3)
    m = make3d.make3d_metrics(make3d.read_make3d_depth(mat), np.full((192, 640), 2.5))
    assert m['abs_rel'] == pytest.approx(0.0) and m['scale'] == pytest.approx(4.0)
    h = make3d.make3d_metrics(np.array([[2., 4.], [10., 80.]]), np.array([[1., 4.], [20., 5.]]), crop=False)
    assert h['abs_rel'] == pytest.approx(0.5) and h['sq_rel'] == pytest.approx(3.5)
    assert h['rmse'] == pytest.approx(np.sqrt(101 / 3)) and h['log10'] == pytest.approx(2 * np.log10(2) / 3)


class _Files(BaseHTTPRequestHandler):
    "Serves server.files {path: bytes} with Range support."
    def log_message(self, *a): pass
    def do_HEAD(self): self._go(True)
    def do_GET(self): self._go()
    def _go(self, head=False):
        data = self.server.files.get(self.path)
        if data is None: self.send_response(404); self.end_headers(); return
        start = int(self.headers['Range'].split('=')[1].split('-')[0]) if self.headers.get('Range') else 0
        self.send_response(206 if start else 200)
        if start: self.send_header('Content-Range', f'bytes {start}-{len(data) - 1}/{len(data)}')
        self.send_header('Content-Length', str(len(data) - start)); self.end_headers()
        if not head: self.wfile.write(data[start:])


@pytest.fixture
def server():
    srv = ThreadingHTTPServer(('127.0.0.1', 0), _Files); srv.files = {}
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield srv, f'http://127.0.0.1:{srv.server_address[1]}'
    srv.shutdown()


def _zip_dir(base, sub):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, 'w') as z:
        for p in sorted((base / sub).rglob('*')):
            if p.is_file(): z.write(p, p.relative_to(base).as_posix())
    return buf.getvalue()


def test_download_resume_and_sha(server, tmp_path):
    srv, base = server
    srv.files['/f.bin'] = data = np.random.default_rng(1).bytes(50_000)
    part = tmp_path / 'f.bin.part'; part.write_bytes(data[:12_345])
    download.download_file(base + '/f.bin', tmp_path / 'f.bin', sha256=hashlib.sha256(data).hexdigest())
    assert (tmp_path / 'f.bin').read_bytes() == data and not part.exists()
    with pytest.raises(download.DownloadError, match='HTTP 404'): download.download_file(base + '/nope', tmp_path / 'n.bin')


def test_prepare_kitti_raw_end_to_end(server, raw, tmp_path):
    "The script against a local mirror: download, verify, extract, JPEG conversion; rerun is idempotent."
    srv, base = server
    root, *_ = raw
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, 'w') as z:
        for n in ('calib_cam_to_cam.txt', 'calib_velo_to_cam.txt', 'calib_imu_to_velo.txt'):
            z.write(root / DATE / n, f'{DATE}/{n}')
    srv.files[f'/raw_data/{DATE}_calib.zip'] = buf.getvalue()
    srv.files[f'/raw_data/{DATE}_drive_0002/{DATE}_drive_0002_sync.zip'] = _zip_dir(root, f'{DATE}/{DATE}_drive_0002_sync')
    out = tmp_path / 'prep'
    cmd = [sys.executable, str(ROOT / 'data_scripts' / 'prepare_kitti_raw.py'), '--out', str(out), '--offline-list',
           '--drives', f'{DATE}_drive_0002', '--no-splits', '--jpeg', '--mirror', base]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)              # a plain-http mirror needs consent
    assert r.returncode != 0 and 'plain http' in r.stderr and '--allow-http' in r.stderr, r.stdout + r.stderr
    assert not (out / 'kitti_raw').exists()
    cmd.append('--allow-http')
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.count('trusted on first use') == 2, r.stdout
    sums = download.read_sha256_file(out / 'archives' / 'SHA256SUMS')             # the digests of the first download
    assert sums == {n.split('/')[-1]: hashlib.sha256(d).hexdigest() for n, d in srv.files.items()}
    drive = out / 'kitti_raw' / DATE / f'{DATE}_drive_0002_sync'
    assert len(list(drive.glob('image_02/data/*.jpg'))) == 4 and not list(drive.glob('image_0*/data/*.png'))
    assert kitti.read_velodyne_bin(drive / 'velodyne_points' / 'data' / '0000000000.bin').shape[1] == 4
    assert not list((out / 'archives').glob('*.zip'))                                  # deleted after extraction
    ds = kitti.KittiRawSnippets(out / 'kitti_raw', [(f'{DATE}/{DATE}_drive_0002_sync', 1, 'l')], 16, 48, img_ext='.jpg')
    assert ds[0]['images'].shape == (3, 3, 16, 48)
    r2 = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r2.returncode == 0 and r2.stdout.count('already extracted') == 2, r2.stdout + r2.stderr


@pytest.mark.parametrize('script', ['prepare_kitti_raw.py', 'prepare_kitti_odometry.py', 'prepare_make3d.py',
                                    'prepare_cityscapes.py'])
def test_dry_run_needs_no_network(script, tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / 'data_scripts' / script), '--out', str(tmp_path / 'o'), '--dry-run'],
                       capture_output=True, text=True, timeout=120, env={'PATH': '/usr/bin:/bin', 'http_proxy': 'http://0.0.0.0:9',
                                                                        'https_proxy': 'http://0.0.0.0:9'})
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'plan' in r.stdout and not (tmp_path / 'o').exists()


def _zip(members: dict) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, 'w') as z:
        for n, d in members.items(): z.writestr(n, d)
    return buf.getvalue()


def test_archives_are_checked_by_sha256(server, tmp_path):
    "first download: digest recorded (trusted on first use, said so); later: a substituted archive of the same size is refused"
    srv, base = server
    good = _zip({'calib.txt': b'P0: 1 2 3\n'})
    evil = _zip({'calib.txt': b'P0: 6 6 6\n'})
    assert len(good) == len(evil) and good != evil
    srv.files['/a.zip'] = good
    arch, dest, logs = tmp_path / 'archives', tmp_path / 'data', []
    download.prepare_archive(base + '/a.zip', arch, dest, allow_http=True, log=logs.append)
    assert any('trusted on first use' in l for l in logs), logs
    assert download.read_sha256_file(arch / 'SHA256SUMS') == {'a.zip': hashlib.sha256(good).hexdigest()}
    (dest / '.extracted' / 'a.zip.done').unlink(); (dest / 'calib.txt').unlink()     # the data is fetched again later
    srv.files['/a.zip'] = evil
    with pytest.raises(download.DownloadError, match='differs from the one recorded at its first download'):
        download.prepare_archive(base + '/a.zip', arch, dest, allow_http=True, log=logs.append)
    assert not (dest / 'calib.txt').exists() and (arch / 'a.zip.bad').exists()
    # known digests (sha256sum format, as --sha256 FILE): a mismatch is refused, a match is said so
    (arch / 'a.zip.bad').unlink()
    known = tmp_path / 'known.sha256'
    known.write_text(f"{hashlib.sha256(good).hexdigest()}  a.zip\n")
    with pytest.raises(download.DownloadError, match='does not match the known digest'):
        download.prepare_archive(base + '/a.zip', tmp_path / 'arch2', tmp_path / 'd2', allow_http=True,
                                 known_sha256=download.read_sha256_file(known), log=logs.append)
    srv.files['/a.zip'] = good
    download.prepare_archive(base + '/a.zip', tmp_path / 'arch2', tmp_path / 'd2', allow_http=True,
                             known_sha256=download.read_sha256_file(known), log=logs.append)
    assert any(l.startswith('a.zip: SHA-256 matches the known digest') for l in logs), logs
    known.write_text('not a digest line\n')
    with pytest.raises(ValueError, match=r'known.sha256:1: expected'): download.read_sha256_file(known)


def test_download_sources_are_https(tmp_path):
    urls = ([u for u, _ in download.MAKE3D_ARCHIVES + download.KITTI_ODOMETRY_ARCHIVES] + download.kitti_raw_archive_urls()
            + [download.KITTI_DEPTH_ANNOTATED[0], download.KITTI_ARCHIVE_LIST_URL])
    assert all(u.startswith('https://') for u in urls), [u for u in urls if not u.startswith('https://')]
    with pytest.raises(download.DownloadError, match=r'plain http.*--allow-http'):
        download.check_source_url('http://example.org/x.zip')
    assert download.check_source_url('http://example.org/x.zip', allow_http=True) == 'http://example.org/x.zip'
    for bad in ('ftp://example.org/x', 'https:///x.zip', 'example.org/x', 'file:///etc/passwd'):
        with pytest.raises(download.DownloadError, match='not a download URL'): download.check_source_url(bad)
    for script in ('prepare_kitti_raw.py', 'prepare_kitti_odometry.py', 'prepare_make3d.py'):
        r = subprocess.run([sys.executable, str(ROOT / 'data_scripts' / script), '--out', str(tmp_path / 'o'),
                            '--mirror', 'kitti.example.org/data'], capture_output=True, text=True, timeout=120)
        assert r.returncode != 0 and 'not a download URL' in r.stderr and not (tmp_path / 'o').exists(), (script, r.stderr)
