"""A stand-in for Stable-Baselines3 2.x (tests/python/standins/README.md): the VecEnv
contract (common.vec_env.VecEnv) and how its off-policy algorithms read a step
(common.buffers_contract.transitions)."""

__version__ = "2.0.0-standin"
