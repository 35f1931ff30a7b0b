"""Unit tests of qspirl.env, one file per module."""
