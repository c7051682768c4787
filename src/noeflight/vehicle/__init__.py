"""The helicopter (Sec. III.A): parameters, 6-DOF model with SCAS and actuators, trim,
linearisation, and the body shape for clearance.

- ``params``: ``HelicopterParams``, ``generic_helicopter()``, ``pack``
- ``state``: the state layout, ``make_state``, ``StateView``
- ``model``: ``derivatives``, ``rk4_step``, ``Helicopter``, and the pure helpers
- ``trim``: ``trim(params, speed_mps, heading_rad, gamma_rad)``
- ``linearize``: ``linearize``, ``linearize_body``
- ``geometry``: ``BodyShape``, ``body_shape(params)``
"""
