# Quarto project for the docs site and the reproducibility report.
# Quarto cannot be installed on the CI machines, so nothing in CI depends on this file;
# on a machine with Quarto: `nbdev_docs` (docs) or `quarto render` (site + report).
project:
  type: website
  output-dir: _docs
  preview:
    port: 3000
    browser: false

format:
  html:
    theme: cosmo
    toc: true
    html-math-method: katex

website:
  title: "depthpose_nb"
  description: "Literate reproduction of Fang & Liu: depth and ego-motion by alternative training and geometric constraints from 3D to 2D"
  navbar:
    background: primary
    search: true
  sidebar:
    style: floating
    contents:
      - auto: "/nbs/*.ipynb"

