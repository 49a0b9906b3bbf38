"""Package metadata comes from settings.ini (nbdev 2 convention); this file only reads it."""
from configparser import ConfigParser
import setuptools

cfg = ConfigParser(delimiters=['='])
cfg.read('settings.ini', encoding='utf-8')
cfg = cfg['DEFAULT']


def extras(c) -> dict:
    """The extras from settings.ini's `*_requirements` lines (its comment says what each is for): `docs` is notebooks +
    export + its own, `dev` is docs + video + its own, each requirement once, in first-seen order."""
    own = {k: c.get(f'{k}_requirements', '').split() for k in ('notebooks', 'export', 'video', 'docs', 'dev')}
    union = lambda *names: list(dict.fromkeys(r for n in names for r in own[n]))
    return {'notebooks': own['notebooks'], 'export': own['export'], 'video': own['video'],
            'docs': union('notebooks', 'export', 'docs'), 'dev': union('notebooks', 'export', 'docs', 'video', 'dev')}


if __name__ == '__main__':      # not on import: tests/test_dependencies.py reads extras()
    setuptools.setup(
        name=cfg['lib_name'],
        version=cfg['version'],
        description=cfg['description'],
        author=cfg['author'],
        author_email=cfg['author_email'],
        license='Apache-2.0',
        keywords=cfg['keywords'].split(),
        packages=setuptools.find_packages(include=[cfg['lib_path'], cfg['lib_path'] + '.*']),
        include_package_data=True,
        python_requires='>=' + cfg['min_python'],
        install_requires=cfg['requirements'].split(),
        extras_require=extras(cfg),
        entry_points={'console_scripts': cfg.get('console_scripts', '').split(),
                      'nbdev': [f"{cfg['lib_path']}={cfg['lib_path']}._modidx:d"]},
        zip_safe=False,
    )
