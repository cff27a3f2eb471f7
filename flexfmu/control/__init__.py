"""Controller designs (frequency-shaped LQG) for paper A, built on python-control."""
