"""Validation of the predicted contact force against simulated collisions of the whole arm
(MuJoCo, the ``validation`` extra; ROS-free). docs/contact-validation.md has the method.

- ``mujoco_model``  the arm from the same URDF plus a body part; M and m_R cross-checked
- ``collision``     one collision (contact spring applied each step) and its converged peak
- ``cases``         postures from real runs × body regions × links × angles × speeds
- ``campaign``      rows, Dask, summary lines (``lwa4 validate-contact``)
- ``figures``       the scatter figure
- ``stress``        cases outside the model's assumptions, reported not tuned
- ``governed``      the governor in the loop: the simulated peak at its v_max
- ``report``        the Markdown tables of a run (targets, durations, gains, stress)
"""

__all__ = ["campaign", "cases", "collision", "figures", "governed", "mujoco_model", "report",
           "stress"]
