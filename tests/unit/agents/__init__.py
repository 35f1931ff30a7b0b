"""Unit tests of qspirl.agents, one file per module."""
