site_name: quadfmu
docs_dir: docs
site_dir: build/site
strict: true
nav:
  - Home: index.md
  - Guide:
      - Commands and the Python API: guide/commands.md
      - Sweeps: guide/sweeps.md
      - Tuning: guide/tuning.md
      - Using the FMUs in other tools: guide/other-tools.md
      - The closed loop in your tool: guide/closed-loop-in-your-tool.md
      - Importing a third-party FMU: guide/third-party-fmus.md
      - Performance: guide/performance.md
  - Architecture: architecture.md
  - Reproduction: reproduction/report.md
  - Tuning studies: tuning/index.md
validation:
  nav:
    omitted_files: info
    not_found: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
