site_name: quadfmu
docs_dir: docs
site_dir: build/site
strict: true
nav:
  - Home: index.md
  - Guide:
      - Commands and the Python API: guide/commands.md
      - Results, CSV, MAT and Parquet: guide/results.md
      - Sweeps: guide/sweeps.md
      - Link models: guide/links.md
      - Tuning: guide/tuning.md
      - Using the FMUs in other tools: guide/other-tools.md
      - The closed loop in your tool: guide/closed-loop-in-your-tool.md
      - Platforms (Linux, Windows, macOS): guide/platforms.md
      - Importing a third-party FMU: guide/third-party-fmus.md
      - "The FMUs' interface and reference results": guide/fmu-interface.md
      - Performance: guide/performance.md
      - Limits, bad input and signals: guide/limits.md
  - FMU reference:
      - fmus/README.md
      - fmus/wiring.md
      - fmus/ASMC.md
      - fmus/Faults.md
      - fmus/MRAC.md
      - fmus/NetworkLink.md
      - fmus/PID.md
      - fmus/QuadrotorPlant.md
      - fmus/Sensor.md
      - fmus/SMC.md
      - fmus/Trajectory.md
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
