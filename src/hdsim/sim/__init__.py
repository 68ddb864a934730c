"""The simulator, its scores and the files every run leaves."""
