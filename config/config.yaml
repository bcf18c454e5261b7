# The pipeline's settings: which scene files (config/scenes/<name>.yaml) to run.
scenes: [rod, cylinder]
