# The documentation site: `./run python -m ntsmc.docs build` regenerates the pages whose numbers come from
# the registry and the records, then builds this into build/site. Nothing is fetched at build time or by
# the built pages: no web fonts (font: false), no plugin that downloads, search built in.
site_name: ntsmc
site_description: Verified nonsingular terminal sliding-mode controllers (Tran & Kang 2015) as FMI 2.0/3.0 FMUs
docs_dir: docs
site_dir: build/site
strict: true
use_directory_urls: true

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - toc.follow
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/brightness-4
        name: Light mode

extra_css:
  - stylesheets/extra.css

plugins:
  - search

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list

# Strict mode (`strict: true` above, and `mkdocs build --strict`, which ntsmc.docs runs) turns each of these
# into an error: a link to a page or an anchor that does not exist, an absolute link, or a page left out of
# the navigation.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

nav:
  - Get started: index.md
  - Install: install.md
  - Use it in your tool:
      - Wiring and coupling: use/index.md
      - fmpy: use/fmpy.md
      - OSP libcosim: use/libcosim.md
      - Ecos: use/ecos.md
      - Simulink: use/simulink.md
      - FMI 3.0 clocks: use/clocks.md
      - OpenModelica and Dymola: use/modelica.md
      - A plant of your own: use/own-plant.md
  - The FMUs: fmus.md
  - FMU reference: fmu-reference.md
  - Gains and certificates: gains.md
  - Certified gain tuning: tune.md
  - Simulation, campaigns and Dask: campaigns.md
  - Actuator limits and discretisation: actuator.md
  - What the paper gets wrong: paper.md
  - Verification: verification.md
  - Performance: performance.md
  - Release bundle: release.md
  - Equations: equations.md
  - Contributing: contributing.md
