"""A pythonfmu (FMI 2.0) slave written for dfid-fmi's tool-export tests: a linear resonator.

m x'' + c x' + k x = F, integrated by RK4 (5 substeps) over each communication step for a constant
(zero-order-hold) force; output x (m) and the spring force k x (N).  Pure Python, no imports
beyond pythonfmu, so the built FMU needs only a Python interpreter to run.
"""
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Resonator2(Fmi2Slave):
    author = "dfid-fmi developers"
    description = "linear mass-spring-damper, force in, position and spring force out"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.c, self.k = 1.0, 6.0, 2500.0
        self.F = 0.0
        self.x = 0.0
        self.v = 0.0
        self.fs = 0.0
        for name in ("m", "c", "k"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        self.register_variable(Real("F", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("fs", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        n = 5
        h = step_size / n
        m, c, k, F = self.m, self.c, self.k, self.F
        x, v = self.x, self.v
        f = lambda x, v: (v, (F - c * v - k * x) / m)
        for _ in range(n):
            s1 = f(x, v)
            s2 = f(x + 0.5 * h * s1[0], v + 0.5 * h * s1[1])
            s3 = f(x + 0.5 * h * s2[0], v + 0.5 * h * s2[1])
            s4 = f(x + h * s3[0], v + h * s3[1])
            x += h / 6.0 * (s1[0] + 2 * s2[0] + 2 * s3[0] + s4[0])
            v += h / 6.0 * (s1[1] + 2 * s2[1] + 2 * s3[1] + s4[1])
        self.x, self.v = x, v
        self.fs = k * x
        return True
