"""The application on top: the CLI, benchmarks, plots, build sheets and the paper report."""
