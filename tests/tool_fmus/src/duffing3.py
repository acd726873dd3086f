"""A pythonfmu3 (FMI 3.0) slave written for dfid-fmi's tool-export tests: a hardening (Duffing) resonator, nonlinear.

m x'' + c x' + k x + k3 x^3 = F, integrated by RK4 (5 substeps) over each communication step for a constant
(zero-order-hold) force; output x (m) and the spring force k x + k3 x^3 (N).  Pure Python, no imports
beyond pythonfmu3, so the built FMU needs only a Python interpreter to run.
"""
from pythonfmu3 import DefaultExperiment, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64


class Duffing3(Fmi3Slave):
    author = "dfid-fmi developers"
    description = "hardening mass-spring-damper (k x + k3 x^3), force in, position and spring force out"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # pythonfmu3 reads the default experiment from the instance (its __init__ sets it to None)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)
        self.m, self.c, self.k, self.k3 = 1.0, 6.0, 2500.0, 2.5e7
        self.F = 0.0
        self.x = 0.0
        self.v = 0.0
        self.fs = 0.0
        self.time = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for name in ("m", "c", "k", "k3"):
            self.register_variable(Float64(name, causality=Fmi3Causality.parameter,
                                        variability=Fmi3Variability.tunable))
        self.register_variable(Float64("F", causality=Fmi3Causality.input))
        self.register_variable(Float64("x", causality=Fmi3Causality.output))
        self.register_variable(Float64("fs", causality=Fmi3Causality.output))

    def do_step(self, current_time, step_size):
        n = 5
        h = step_size / n
        m, c, k, k3, F = self.m, self.c, self.k, self.k3, self.F
        x, v = self.x, self.v
        f = lambda x, v: (v, (F - c * v - k * x - k3 * x ** 3) / m)
        for _ in range(n):
            s1 = f(x, v)
            s2 = f(x + 0.5 * h * s1[0], v + 0.5 * h * s1[1])
            s3 = f(x + 0.5 * h * s2[0], v + 0.5 * h * s2[1])
            s4 = f(x + h * s3[0], v + h * s3[1])
            x += h / 6.0 * (s1[0] + 2 * s2[0] + 2 * s3[0] + s4[0])
            v += h / 6.0 * (s1[1] + 2 * s2[1] + 2 * s3[1] + s4[1])
        self.x, self.v = x, v
        self.time = current_time + step_size
        self.fs = k * x + k3 * x ** 3
        return True
