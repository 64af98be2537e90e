"""URDF generators of the project's own models: the compass walker, the five-link biped RABBIT, a lifter,
the Witkin & Kass jumper (reached as `spacetime.model.compass_walker_urdf`, ...)."""
