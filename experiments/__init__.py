"""Experiments: thin scripts that assemble hdsim's parts and print."""
