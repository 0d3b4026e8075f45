"""fismc: fractional integral sliding mode control of underwater manipulators.

A python-control toolbox for the system of Han et al., "Tracking Control of an
Underwater Manipulator Using Fractional Integral Sliding Mode and Disturbance
Observer": plant, reference, observer, controllers and disturbances as
`control.NonlinearIOSystem` blocks, the paper's cases, and FMU export/import.
"""

__version__ = "0.1.0"
