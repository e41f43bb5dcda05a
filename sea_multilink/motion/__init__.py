"""Reference motions: trajectories (:mod:`.trajectory`), scenarios and the home pose
(:mod:`.scenario`)."""
