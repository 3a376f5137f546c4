"""Reporting: the paper's tables, the studies, the figures and the results index."""
