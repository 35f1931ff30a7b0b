"""Unit tests of qspirl.hardware, one file per module."""
