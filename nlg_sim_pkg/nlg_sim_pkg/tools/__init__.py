"""Command-line front ends of nlg-sim."""
