"""Skeleton, body models and keypoint maps."""
