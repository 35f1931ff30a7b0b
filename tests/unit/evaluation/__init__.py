"""Unit tests of qspirl.evaluation, one file per module."""
