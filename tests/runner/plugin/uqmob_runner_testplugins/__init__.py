"""Real backends for the runner's tests: slow, failing for some samples, and a drifting 'rover'."""
