"""What a run leaves behind: trajectories.csv / summary.json (``export``), the CSV text of whole arrays
(``csvtext``) and the run's figures (``plots``)."""
