# Everything a run writes (artifacts, runs, sweeps, analyses) lands under `root`, a folder
# that holds no code; relative paths resolve against the working directory.
root: outputs
artifacts: artifacts
runs: runs
