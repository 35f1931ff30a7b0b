"""Unit tests of qspirl.report, one file per module."""
