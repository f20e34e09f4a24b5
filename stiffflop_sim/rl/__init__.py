"""RL: the dm_control suite (``suite``: Physics, the ``reach`` and ``press`` tasks, ``SUITE``)
and its Gymnasium environments (``gym_envs``).

A newcomer opens ``suite`` first.
"""
