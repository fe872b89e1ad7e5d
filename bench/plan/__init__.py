"""What a run will do: suites, formulations, and the scenarios facade it uses."""
