"""Unit tests of qspirl.pipeline, one file per module."""
