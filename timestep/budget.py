"""Memory budgets: how much of its working data a run holds at a time.

The driver (:mod:`~flexarm.timestep.driver`) evaluates a system's coefficients a *chunk* of steps
at a time, about :data:`CHUNK_BYTES` of them (:data:`TRANSITION_BYTES` of step matrices for the
transition kernel); within a chunk a solver forms what its steps read a *block* of times at a
time, about :data:`BLOCK_BYTES`, so that it is still in cache when the steps use it. The budgets
bound a run's memory whatever its length or size. A module that uses one imports its name from
here (a test that shrinks a budget patches that module's name).
"""

#: Bytes of coefficients the direct and compiled kernels evaluate at a time (a chunk of steps,
#: :attr:`~flexarm.timestep.driver.System.step_bytes` each; 16 to 4096 steps).
CHUNK_BYTES = 32e6
#: Bytes of step matrices (d + 1)^2 the transition kernel builds for a chunk of steps (64 to 8192).
TRANSITION_BYTES = 32e6
#: Bytes a solver forms at once within a chunk: the banded matrices of a block of times for the
#: numpy kernels (:class:`flexarm.fem.assembly.FormedOps`), the kinematics' share of the terms
#: beyond first order (the solvers' ``higher_order.stepper``).
BLOCK_BYTES = 8e6
