"""Rendered video (MuJoCo offscreen, software GL), plots and the HTML report of a capture."""
