"""``python -m ballscrew_cosim.fmi.native``: print the Python environment file of this interpreter.

Save it and point ``BALLSCREW_FMU_PYTHON_ENV`` at it to run the FMUs in a native host with this
Python environment instead of the one they were built in.
"""
from ballscrew_cosim.fmi.native import environment_text

print(environment_text(), end="")
