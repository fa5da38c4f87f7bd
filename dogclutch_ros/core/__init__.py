"""ROS-free core: parameters, automaton, exact simulator. Importable without rclpy."""
from .automaton import initial_state, L1, L2, L3, L4, L5, sleeve_gear, stage, State, wrap
from .params import from_values, load_file, ParameterError, Params
from .simulator import Simulator, Transition

__all__ = ['L1', 'L2', 'L3', 'L4', 'L5', 'State', 'initial_state', 'sleeve_gear', 'stage', 'wrap',
           'ParameterError', 'Params', 'from_values', 'load_file', 'Simulator', 'Transition']
