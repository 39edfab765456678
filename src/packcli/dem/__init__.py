"""The DEM layer: decks rendered from templates, LIGGGHTS runs, their results."""

# a run's wall-clock limit unless the user sets one (--timeout). Here, not in runner.py, so that
# the command line can show it as a default without importing the DEM layer at start-up (that
# import costs ~0.9 s: numpy, scipy, the experiments)
RUN_TIMEOUT_S = 3600.0
