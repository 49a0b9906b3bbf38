"""benchmarks/gpu_check.sh: its offline wheel list pins what settings.ini pins, a bad WHEELS folder stops it at once, and
a spent DEADLINE_S skips the parts but still writes the JSON."""
import configparser, json, os, re, subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / 'benchmarks' / 'gpu_check.sh'

def pins(lines) -> dict:
    "{normalised name: version} of the `name==version` requirements among `lines`."
    out = {}
    for req in lines:
        m = re.fullmatch(r'([A-Za-z0-9_.\-]+)==([^\s;,]+)', req.strip())
        if m: out[re.sub(r'[-_.]+', '-', m.group(1)).lower()] = m.group(2)
    return out

def wheel_pins() -> dict:
    return pins(l for l in (ROOT / 'benchmarks' / 'gpu_wheels.txt').read_text().splitlines() if not l.startswith('#'))

def settings_pins() -> dict:
    cfg = configparser.ConfigParser(); cfg.read(ROOT / 'settings.ini')
    return pins(' '.join(cfg['DEFAULT'][k] for k in ('requirements', 'dev_requirements')).split())

def test_pins_parse():
    assert pins(['kornia==0.9.2', 'torch>=2.1,<2.15', 'Nest_Asyncio2==1.7.4']) == {'kornia': '0.9.2', 'nest-asyncio2': '1.7.4'}

def test_wheels_pin_the_versions_settings_ini_pins():
    wheels, settings = wheel_pins(), settings_pins()
    for name in ('kornia', 'papermill', 'nbdev'):              # the script needs each; settings.ini pins each
        assert name in wheels, f'benchmarks/gpu_wheels.txt lacks {name}'
    differ = {n: (v, wheels[n]) for n, v in settings.items() if n in wheels and wheels[n] != v}
    assert not differ, f'settings.ini vs benchmarks/gpu_wheels.txt (settings, wheels): {differ}; update the wheel list'

def test_wheel_list_is_one_version_each():
    names = [l.split('==')[0].lower().replace('_', '-') for l in (ROOT / 'benchmarks' / 'gpu_wheels.txt').read_text().splitlines()
             if l.strip() and not l.startswith('#')]
    assert len(names) == len(set(names)) and len(names) == len(wheel_pins())   # every line pinned, no name twice

def test_script_parses():
    subprocess.run(['bash', '-n', str(SCRIPT)], check=True)

def test_missing_wheels_stop_before_any_part(tmp_path):
    out = tmp_path / 'check'
    r = subprocess.run(['bash', str(SCRIPT), str(out)], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, WHEELS=str(tmp_path / 'no_such_folder')))
    assert r.returncode == 1
    assert 'no wheels in WHEELS=' in r.stderr and 'make gpu-wheels' in r.stderr, r.stderr
    assert list(out.iterdir()) == []                           # no part ran

def test_a_spent_deadline_skips_every_part_and_still_writes_the_json(tmp_path):
    out = tmp_path / 'check'
    r = subprocess.run(['bash', str(SCRIPT), str(out)], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, DEADLINE_S='1', DEVICE='cpu'))
    assert r.returncode == 0, r.stderr
    res = json.loads((out / 'gpu_check.json').read_text())
    parts = res['parts']
    assert {'render', 'cuda_cells_08_icp', 'step_time_fp32', 'step_time_bf16', 'smoke_train', 'step_time_compile'} <= set(parts)
    for name, rec in parts.items():
        assert (rec['ok'], rec['rc']) == (False, -1) and rec['log_tail'].startswith('skipped: DEADLINE_S=1'), (name, rec)
    assert 'wrote' in r.stdout.splitlines()[-1]
