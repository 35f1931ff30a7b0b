"""Unit tests of qspirl, one file per module."""
