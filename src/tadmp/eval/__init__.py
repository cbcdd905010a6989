"""Evaluation: batch classification of recordings, metrics, experiments, figures and reports."""
