"""A results folder: its files (storage, rows, meta), reading it back (reader,
metrics), judging answers (judge, claims, the qpbenchmark criterion)."""
