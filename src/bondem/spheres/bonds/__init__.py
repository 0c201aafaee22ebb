"""The 3D bond of spheres (issue 33): the seed's Lagrangian bond in 3D, with bending and
twist, exact work conjugates and objective dashpots. ``geometry``: kinematics and loads;
``layout``: the columns of the bond arrays."""
