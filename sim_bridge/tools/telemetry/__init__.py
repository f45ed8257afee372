"""Telemetry after the run and in a viewer: the tools side of fcs.runtime.telemetry.

  readback      read_rrd(): an .rrd read back (rows, text logs, static styles, blueprint) for tests and checks
  merge         merge_rrd(): the per-process .rrd files of a run merged into one (the bundled rerun CLI)
  screenshot    render_screenshot(): a dashboard PNG with the bundled viewer, headless, on the CPU

Nothing of a run's processes imports these (an import-linter contract in pyproject.toml): the recording
itself, its sinks and the dashboard sent with it (fcs.runtime.telemetry.blueprint, panels) are the runtime's.
"""
