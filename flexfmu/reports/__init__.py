"""Reports that rebuild the papers' tables and figures from co-simulation."""
