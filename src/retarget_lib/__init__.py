"""Facial animation retargeting library."""
