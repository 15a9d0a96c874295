"""Run directories: validated inputs, manifest (status, timings, seed, hashes, versions), atomic results."""

from pavedem.runs.rundir import RunDir, input_hash, new_run, open_run, run_path

__all__ = ["RunDir", "new_run", "run_path", "open_run", "input_hash"]
