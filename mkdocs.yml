# The documentation site: `mkdocs build --strict` (pip install -e '.[docs]'); `.ci/run` builds it,
# tests/test_docs_site.py builds it and opens it in headless Chromium.
site_name: natmo
site_description: Natural-looking humanoid motion after Harada, Hauser, Bretl and Latombe
site_dir: build/site
use_directory_urls: false        # the built site opens from file:// as it is
theme:
  name: material
  font: false                    # no web fonts: the site needs no network
  features: [navigation.sections, navigation.top, content.code.copy]
hooks: [docs/scripts/hooks.py]   # stages the package's sources for mkdocstrings (see the hook)
exclude_docs: |
  scripts/
  results/sections/
  results/summary.md
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - The robot and the dynamics core: robot.md
  - The paper's method: method.md
  - Motion primitives: primitives.md
  - The planner: planner.md
  - Environments:
      - Overview: environments/index.md
      - LadderClimb-v0: environments/ladder-climb.md
      - FlatWalk-v0: environments/flat-walk.md
      - Course-v0: environments/course.md
      - LadderReach-v0: environments/ladder-reach.md
      - RungClimbRSI-v0: environments/rung-climb-rsi.md
  - Validation and the controller: validation.md
  - Timing: timing.md
  - Benchmarks and how to read them: benchmarks.md
  - Results: results/index.md
  - RL baseline and scale-out: rl.md
  - Errors and bad input: errors.md
  - Design notes: design.md
  - API reference:
      - Core (layer 0): api/core.md
      - natmo.robot (layer 1): api/robot.md
      - natmo.world (layer 2): api/world.md
      - natmo.primitives (layer 3): api/primitives.md
      - natmo.envs (layer 3): api/envs.md
      - natmo.planner (layer 4): api/planner.md
      - natmo.bench (layer 5): api/bench.md
      - natmo.rl (layer 5): api/rl.md
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets: {base_path: [docs], check_paths: true}
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [build/docs-src]
          options:
            docstring_style: google
            # natmo's docstrings document related parameters together ("width, height: ...") and
            # leave types to the annotations
            docstring_options: {warn_unknown_params: false, warn_missing_types: false}
            show_source: false
            show_submodules: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
