"""The built-in rate-feedback detumbling law as a pythonfmu FMU (issue 31 item 9): the same
inputs, outputs and parameters as the C example ../rate_feedback, and the same arithmetic in
the same order (Python floats are IEEE doubles rounded after every operation, with no
fused multiply-add), so its outputs equal the C FMU's and the built-in law's bit for bit.

    pythonfmu build -f rate_feedback_py.py     # writes RateFeedbackPy.fmu

The FMU's binary embeds no interpreter: it calls the Python of the process that loads it
(docs/fsw-fmu.md, "Exporting from other tools", for what that means for adcs-mc).
"""
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real

INPUTS = ["gyro_x_rad_s", "gyro_y_rad_s", "gyro_z_rad_s", "mag_x_T", "mag_y_T", "mag_z_T"]
OUTPUTS = ["m_cmd_x_Am2", "m_cmd_y_Am2", "m_cmd_z_Am2"]


class RateFeedbackPy(Fmi2Slave):
    author = "adcs-mc examples"
    description = "rate-feedback detumbling law m = b x (-k w) / |b|^2 for t_k >= wait_s"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in INPUTS + OUTPUTS:
            setattr(self, name, 0.0)
        self.gain_Nms = 1.6246e-4
        self.wait_s = 30.0
        for name in INPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        # initial="exact" (start 0, the output before the first doStep): with pythonfmu's
        # default ("calculated") the outputs would belong in ModelStructure/InitialUnknowns,
        # which pythonfmu 0.7.0 does not write, and FMPy's validation refuses the FMU.
        for name in OUTPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        initial=Fmi2Initial.exact))
        for name in ["gain_Nms", "wait_s"]:
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        # rate_feedback_law.h: the wait rule, then m = (b x (-k w)) / |b|^2.
        m = (0.0, 0.0, 0.0)
        if current_time >= self.wait_s - 1e-9 * step_size:
            bx, by, bz = self.mag_x_T, self.mag_y_T, self.mag_z_T
            b2 = bx * bx + by * by + bz * bz
            if b2 != 0.0:
                ng = -self.gain_Nms
                ux, uy, uz = self.gyro_x_rad_s * ng, self.gyro_y_rad_s * ng, self.gyro_z_rad_s * ng
                m = ((by * uz - bz * uy) / b2, (bz * ux - bx * uz) / b2, (bx * uy - by * ux) / b2)
        self.m_cmd_x_Am2, self.m_cmd_y_Am2, self.m_cmd_z_Am2 = m
        return True
