"""The beat-time chooser's training config: every hyper-parameter and tuning grid, its default the shipped value.

What shipped (models 0.8.3): the chooser of models/BEAT_TIME.md, trained for 600 steps logged every 100 (its table's
last row; tools/train-beat.sh passed --steps 600 until the defaults were made that), then the tunings whose tables
are in BEAT_TIME.md and whose chosen weights are the manifest's beat_time.weights (pulse 1.0, echo 64.0). The
chooser network's sizes are beat.network.CHOOSER. The command line (python -m nonstop.beat.chooser) sets any of these
with its flags; tools/train-beat.sh sets none.
"""

from dataclasses import dataclass


@dataclass
class ChooserConfig:
    # where: the data, the shared annotations, the shipped models (banks, TransitBank, normalisation), the run
    data: str = "../data"
    shared: str = "../../shared/data"
    models: str = "../models"
    out: str = "runs/beat"
    # training (beat.train_chooser)
    seed: int = 0  # torch's and the batches' generator
    threads: int = 1  # torch CPU threads
    steps: int = 600
    batch: int = 32  # boundaries per step
    lr: float = 5e-4  # AdamW
    weight_decay: float = 0.05
    smooth: float = 0.2  # label smoothing of the choice's cross-entropy
    stretch: float = 0.1  # the past stretched in time by up to this share (beat.examples.sample)
    log_every: int = 100  # validation, the music's share and the checkpoint of the lowest validation loss
    val: bool = True  # hold validation songs out of the fit (beat.examples.validation_songs)
    log_pairs: int = 60  # fixed pasts of the music's share at each logged step
    log_rules: tuple = (4.0, 2.0)  # (rhythm, energy) of the logged "share, with rules"
    share: float = 0.55  # the music's share of the choice to reach on the validation songs (every weight's pick)
    # the music's weights scored after training: every (temperature, rhythm, energy)
    temperatures: tuple = (1.0, 2.0, 4.0)
    rhythms: tuple = (0.0, 2.0, 4.0, 8.0)
    energies: tuple = (0.0, 1.0, 2.0, 4.0)
    # the bar-pulse prior's weights (beat.tune --tune-pulse), each danced for this long
    pulses: tuple = (0.0, 0.5, 1.0, 2.0)
    pulse_seconds: float = 60.0
    # the bar echo's weights (beat.tune --tune-echo), take 7 danced for this long (take 0 whole)
    echoes: tuple = (0.0, 4.0, 8.0, 16.0, 32.0, 64.0)
    echo_second_s: float = 45.0
    # export (beat.export)
    temperature: float = 1.0  # the loop's draw temperature, manifest beat_time.temperature
    version: str | None = None  # the manifest's version (None: keep the one there)
    machine: str = "the project's shared 2-core CPU box, Debian 12, no GPU"  # BEAT_TIME.md: where it trained
