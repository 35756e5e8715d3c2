"""Rendering trees and runs for people: outlines, diagrams, narratives, plots."""
