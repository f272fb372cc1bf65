"""The whole chain from Python: relay experiment -> limit cycle -> model -> PID -> robustness.

Run: python examples/quickstart.py
"""

from relaytune.identification import identify
from relaytune.plants import parse_plant_spec
from relaytune.relay import Relay, simulate_relay_experiment
from relaytune.signals import measure_limit_cycle
from relaytune.tuning import robustness, tune_pid

# the process (unknown in a real test) and a relay with a little hysteresis against noise
plant = parse_plant_spec("sopdt:K=2,T1=3,D=0.5")
experiment = simulate_relay_experiment(plant, Relay(amplitude=1.0, hysteresis=0.02),
                                       noise_std=0.005, rng=1)

cycle = measure_limit_cycle(experiment.to_recording())
print(f"limit cycle: amplitude {cycle.amplitude:.4f}, period {cycle.period:.4f} s, "
      f"{cycle.cycles_used} cycles")

model = identify(experiment.to_recording(), model="sopdt")
print(f"identified ({model.method}): {model.model.spec}")

tuning = tune_pid(model.model)
print(f"PID ({tuning.rule}): kp={tuning.kp:.3f} ki={tuning.ki:.3f} kd={tuning.kd:.3f}")
print(f"on the true plant: Ms = {robustness(plant, tuning.pid).ms:.2f}")
