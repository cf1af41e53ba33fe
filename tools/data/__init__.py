"""Fetching (from package registries) and loading of the training, validation and evaluation files."""
