"""Running a plan: the runner, its executors, workers, sources and the lock."""
