"""A clock the unit tests move by hand (the ROS-free parts of gear_dynamics take one)."""


class FakeClock:
    def __init__(self, now=100.0):
        self.now = now

    def __call__(self):
        return self.now

    def advance(self, seconds):
        self.now += seconds
        return self.now
