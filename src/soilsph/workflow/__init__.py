"""Around the engine: the pipeline's settings, parameter sweeps, the stability catalogue
and the figures, each reading or writing files under results/."""
