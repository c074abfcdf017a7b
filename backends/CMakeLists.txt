# Physics engines behind sim::PhysicsBackend, one folder each (added by the physics issues).
