site_name: dfid-fmi
site_description: Drive file identification (DFID) for FMU test-rig plants
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - Your own FMU: guide/own-fmu.md
      - FMU sample conventions: fmu-conventions.md
      - Identification: guide/identification.md
      - Drive file iteration: guide/iteration.md
      - Update laws: guide/laws.md
      - MIMO and long records: guide/mimo.md
      - Physical rigs (dfid iterate): guide/physical-rigs.md
      - Campaigns: guide/campaigns.md
      - Acceptance and pseudo-damage: guide/acceptance.md
      - Reports: guide/reports.md
      - Test-lab practicalities: guide/practicalities.md
      - The plant zoo: guide/zoo.md
      - The paper's studies: guide/paper.md
  - Benchmark results:
      - Overview: benchmarks/index.md
      - The plant zoo: benchmarks/zoo.md
      - Tool-exported FMUs: benchmarks/tool-fmus.md
  - Developers:
      - Architecture and layout: dev/architecture.md
      - Development: development.md
  - API reference:
      - Overview: api/index.md
      - dfid_fmi: api/dfid_fmi.md
      - rig: api/rig.md
      - identify: api/identify.md
      - iterate: api/iterate.md
      - adaptive-frf parts: api/adaptive-frf.md
      - spec: api/spec.md
      - runner: api/runner.md
      - campaign: api/campaign.md
      - external: api/external.md
      - runfolder: api/runfolder.md
      - zoo: api/zoo.md
      - metrics: api/metrics.md
      - targets: api/targets.md
      - io, rpc, alignment: api/io.md
      - bundled, describe: api/fmus.md
      - report: api/report.md
      - experiments: api/experiments.md
      - errors: api/errors.md
      - files: api/files.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
