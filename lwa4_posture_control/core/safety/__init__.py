"""Contact safety beyond the paper (ISO/TS 15066 power and force limiting): the closest point of
the arm to the person and the reflected mass there, the body model, the speed governor, the
person as the monitor sees them and the simulated person's paths. Not a certified safety
function."""
