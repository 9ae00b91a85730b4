"""Thin pipelines that join the stages: resumable tracking runs, ``capture`` and ``demo``."""
