"""Unit tests of qspirl.training, one file per module."""
