"""Terrain models a third party might write, for the step-size and energy tests."""
