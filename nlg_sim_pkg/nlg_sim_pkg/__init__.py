"""nlg-sim: lateral (shimmy) dynamics of a dual-wheel nose landing gear.

Subpackages: ``core`` (numpy only, no ROS), ``nodes`` (ROS 2 front end), ``tools`` (command-line
front ends).
"""

__version__ = '0.1.0'
