"""Parameters of ``train-planner``: the paper's transformer planner, its data, schedule and checkpoints.

Defaults are the paper's (section IV-C: M_l = 5 scans, M_a = 5 actions) and, where the paper is silent,
the public code's (``LfD_2D/params.json``, ``LfD_2D/models.py``, ``LfD_2D/LfD_main.py`` and
``LfD_2D/dataloader.py`` of ``Saadmaghani/LfH-CP``; docs/method.md section 10). One step is one optimiser
step on one batch; the public code's 30,000 "epochs" of 10 batches are 300,000 steps.

Each size has its own range, and together they are bounded too (checked before anything is built):
at most MAX_PARAMETERS parameters, and at most MAX_TRAINING_BYTES for one training step by
:meth:`PlannerConfig.training_bytes`' estimate, so that sizes no machine trains are refused with the
key to lower instead of failing in torch's allocator.
"""

from __future__ import annotations

from itertools import pairwise
from typing import Annotated, Literal

from pydantic import Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

from lfhcp_data.config.base import MAX_SEED, StrictModel

SequenceKind = Literal["critical", "open_space"]
MAX_PARAMETERS = 100_000_000  # 115x the paper's network: 0.4 GB of weights, 1.6 GB with gradients and Adam
MAX_TRAINING_BYTES = 32 << 30  # one training step; the paper's sizes and batch of 512 take about 1 GB
BEAMS = 720  # beams of a scan (dataset format v1)
#: The keys the parameter count and the training memory depend on, one of which an error names.
SIZE_KEYS = (
    "embed_dim",
    "heads",
    "layers",
    "feedforward",
    "cnn_channels",
    "cnn_kernel",
    "history",
    "horizon",
)


class PlannerConfig(StrictModel):
    """The planner's architecture, its training data and augmentation, the optimiser and the schedule.

    Besides each key's range, the sizes together are bounded: at most 100,000,000 parameters and an
    estimated 32 GiB for one training step (the methods parameters and training_bytes count them).
    """

    # The windows (docs/method.md section 10).
    history: int = Field(
        5,
        ge=1,
        le=46,
        description="L: scans and past actions per input, one transformer position each (scans at 10 Hz; paper M_l = 5; public params.json:61 says 10, LfD_main.py:279 defaults to 20, run_main.slurm to 3).",
    )
    horizon: int = Field(
        5,
        ge=1,
        le=46,
        description="N: future actions predicted at every position (actions at 10 Hz; paper M_a = 5; public params.json:69 says 5, LfD_main.py:280 defaults to 1, run_main.slurm to 10).",
    )

    # The network (LfD_2D/models.py:23-93, sizes from params.json:57-70).
    cnn_channels: tuple[Annotated[int, Field(ge=1, le=1024)], ...] = Field(
        (16, 32),
        strict=False,
        min_length=1,
        max_length=8,
        description="Output channels of the per-scan Conv1d layers, each kernel cnn_kernel, padding cnn_kernel // 2, then ReLU: 1 to 1024 each (channels; params.json:67, models.py:54-57; paper: a 2-layer 1D CNN).",
    )
    cnn_kernel: int = Field(
        5,
        ge=1,
        le=63,
        description="Kernel of every per-scan Conv1d layer (beams; params.json:68; paper: kernel size 5).",
    )
    embed_dim: int = Field(
        256,
        ge=4,
        le=4096,
        description="Transformer width d_model, the scan and past-action embedding (features; params.json:62; paper: 256-dimensional latent space). The goal MLP is embed_dim // 4 wide (models.py:79-83).",
    )
    heads: int = Field(
        2,
        ge=1,
        le=64,
        description="Attention heads per encoder layer (heads; params.json:63; paper: two attention heads).",
    )
    layers: int = Field(
        2,
        ge=1,
        le=64,
        description="Post-norm TransformerEncoder layers (layers; params.json:64; paper: two encoder layers).",
    )
    feedforward: int = Field(
        256,
        ge=2,
        le=16384,
        description="Feed-forward width of each encoder layer; the head's first hidden layer is feedforward // 2 (features; params.json:65, models.py:87; paper: 256-dimensional feed-forward network).",
    )
    dropout: float = Field(
        0.1,
        ge=0,
        lt=1,
        description="Dropout after the positional encoding, inside the encoder layers and in the head (probability; params.json:66, models.py:65, 72, 89, 92).",
    )

    # Augmentation and clipping (LfD_2D/dataloader.py:232-273, LfD_main.py:109-110).
    flip_probability: float = Field(
        0.5,
        ge=0,
        le=1,
        description="Chance that a training item is mirrored: beams reversed, omega of every action and the goal's y negated (probability; dataloader.py:239-250).",
    )
    max_range: float = Field(
        5.0,
        gt=0,
        le=100,
        description="Scans are clipped to this range before noise, in training, validation and test (m; params.json:30, dataloader.py:254-262).",
    )
    noise_sigma: float = Field(
        0.03,
        ge=0,
        le=10,
        description="Standard deviation of the Gaussian noise added to every training beam after clipping (m; params.json:32, dataloader.py:265-273).",
    )

    # The data (several datasets and both sequence kinds may be mixed).
    kinds: tuple[SequenceKind, ...] = Field(
        ("critical", "open_space"),
        strict=False,
        min_length=1,
        max_length=2,
        description="Sequence kinds (samples.parquet kind) trained, validated and tested on (the public code trains on a critical-point and an open-space demo folder, params.json:4-7).",
    )
    kind_weights: tuple[float, ...] = Field(
        (),
        strict=False,
        max_length=2,
        description="Share of every training batch drawn from each kind of `kinds`, in that order (relative weights); empty: in proportion to the kinds' training items, as the public code's concatenated folders are (dataloader.py:49-94).",
    )
    shuffle_chunks: int = Field(
        128,
        ge=1,
        le=100_000,
        description="Chunks the training order mixes at any time (a sliding chunk shuffle, lfhcp_data.planner.mixing): a batch draws from about this many chunks (with 50 samples a window and 32 sequences a chunk, about 0.64 windows each), and every loader process caches as many decoded chunks, about 2.3 MB each (chunks).",
    )
    split_block_steps: int = Field(
        0,
        ge=0,
        le=100_000_000,
        description="Odometry steps per block of windows assigned to one split (steps; 0: each dataset's own default, dataset.json splits.block_steps, 2,490 as published). A short recording needs smaller blocks for val and test to get windows.",
    )
    dataset_weights: tuple[float, ...] = Field(
        (),
        strict=False,
        max_length=64,
        description="Share of every training batch drawn from each DATASET, in command-line order (relative weights); empty: in proportion to their training items (the public code concatenates its folders, dataloader.py:49-94).",
    )

    # Optimisation (LfD_main.py:131, 169, 188).
    batch_size: int = Field(
        512,
        ge=1,
        le=65_536,
        description="Items per optimiser step; with the network's sizes, at most 32 GiB of estimated training memory (items; params.json:11).",
    )
    learning_rate: float = Field(
        3e-4,
        gt=0,
        le=1,
        description="Adam learning rate, constant: no weight decay, no scheduler (params.json:14, LfD_main.py:131).",
    )
    grad_clip_norm: float = Field(
        1.0,
        gt=0,
        le=1e6,
        description="Gradients are clipped to this total L2 norm before each step (params.json:36, LfD_main.py:188).",
    )
    steps: int = Field(
        300_000,
        ge=1,
        le=100_000_000,
        description="Optimiser steps of the whole run (steps; public: 30,000 epochs of 10 batches, params.json:10-12).",
    )

    # Schedule of the side work: log, validation, checkpoints, test.
    log_every: int = Field(
        10,
        ge=1,
        le=1_000_000,
        description="Steps per training_log row: mean train loss and grad norm, samples/s over the interval (steps).",
    )
    validate_every: int = Field(
        5000,
        ge=1,
        le=100_000_000,
        description="Steps between validation losses, and after the last step; a multiple of log_every (steps; public test_freq 500 epochs = 5,000 steps, params.json:17).",
    )
    val_batches: int = Field(
        8,
        ge=1,
        le=100_000,
        description="Validation items: this many batches of batch_size, drawn once (seeded, spread over the whole val split, mixed as training is) and reused at every validation (batches).",
    )
    checkpoint_every: int = Field(
        1000,
        ge=1,
        le=100_000_000,
        description="Steps between resumable checkpoints, and after the last step; a multiple of log_every (steps).",
    )
    snapshots: tuple[Annotated[int, Field(ge=1)], ...] = Field(
        (),
        strict=False,
        max_length=64,
        description="Steps, increasing and below steps, at which the weights are also written as a planner folder of their own, snapshots/STEP/, whose config says steps = STEP: what a training of STEP steps gives, since weights never depend on the schedule's length (constant learning rate, the same batches), so one run measures a schedule's curve in closed loop (steps).",
    )
    test_batches: int = Field(
        0,
        ge=0,
        le=10_000_000,
        description="Test items for the final metrics: 0 = every item of the test split; else this many batches of batch_size, a seeded subset spread over the split (batches).",
    )

    # Reproducibility and speed.
    seed: int = Field(
        0,
        ge=0,
        le=MAX_SEED,
        description="Seed of the initial weights, the data order, dropout, the flips and the noise, and the validation and test subsets.",
    )
    deterministic: bool = Field(
        True,
        description="Use torch's deterministic algorithms, so a resumed run ends with the weights of an uninterrupted one (same machine, device and thread count).",
    )
    precision: Literal["fp32", "bf16"] = Field(
        "fp32",
        description="Arithmetic of the forward pass and the loss: fp32, or bf16 mixed precision (torch.autocast to bfloat16; weights, gradients and Adam stay fp32), for a GPU with bfloat16 units. The public code trains in fp32.",
    )
    loader_workers: int = Field(
        1,
        ge=0,
        le=64,
        description="DataLoader worker processes gathering training batches; changes speed only, never the batches (processes; public LfD_main.py:337 uses SLURM_CPUS_PER_TASK).",
    )

    @model_validator(mode="after")
    def _consistent(self) -> PlannerConfig:
        if self.history + self.horizon > 47:
            raise ValueError(
                f"history ({self.history}) + horizon ({self.horizon}) must not exceed the 47 scans of a sequence"
            )
        if self.cnn_kernel % 2 == 0:
            raise ValueError(
                f"cnn_kernel ({self.cnn_kernel}) must be odd, so padding cnn_kernel // 2 keeps the 720 beams"
            )
        if self.embed_dim % self.heads:
            raise ValueError(f"embed_dim ({self.embed_dim}) must be divisible by heads ({self.heads})")
        for name in ("validate_every", "checkpoint_every"):
            if getattr(self, name) % self.log_every:
                raise ValueError(
                    f"{name} ({getattr(self, name)}) must be a multiple of log_every ({self.log_every})"
                )
        if list(self.snapshots) != sorted(set(self.snapshots)) or any(
            s >= self.steps for s in self.snapshots
        ):
            raise ValueError(
                f"snapshots {list(self.snapshots)} must increase and lie below steps ({self.steps})"
            )
        if len(set(self.kinds)) != len(self.kinds):
            raise ValueError(f"kinds {list(self.kinds)} name a kind twice")
        if self.kind_weights and len(self.kind_weights) != len(self.kinds):
            raise ValueError(f"kind_weights has {len(self.kind_weights)} weights for {len(self.kinds)} kinds")
        if any(w <= 0 for w in (*self.kind_weights, *self.dataset_weights)):
            raise ValueError("kind_weights and dataset_weights must be positive")
        if self.parameters() > MAX_PARAMETERS:
            self._too_large(
                "parameters",
                f"the network of {self._sizes()} has {self.parameters():,} parameters, more than the "
                f"{MAX_PARAMETERS:,} a planner may have",
                SIZE_KEYS,
            )
        if self.training_bytes() > MAX_TRAINING_BYTES:
            self._too_large(
                "training_bytes",
                f"a training step of batch_size {self.batch_size} with the network of {self._sizes()} takes about "
                f"{self.training_bytes() / 2**30:,.1f} GiB, more than the {MAX_TRAINING_BYTES / 2**30:.0f} GiB "
                "a planner may take",
                (*SIZE_KEYS, "batch_size"),
            )
        return self

    def _sizes(self) -> str:
        """The size keys and their values, for an error: 'embed_dim 256, heads 2, ...'."""
        values = {key: getattr(self, key) for key in SIZE_KEYS}
        return ", ".join(f"{k} {list(v) if isinstance(v, tuple) else v}" for k, v in values.items())

    def _too_large(self, measure: str, problem: str, keys: tuple[str, ...]) -> None:
        """Raise a validation error at the key of ``keys`` whose default lowers ``measure`` the most
        (the one to change), so the error names the --set or file line that set it."""
        fields = type(self).model_fields
        key = min(keys, key=lambda k: getattr(self.model_copy(update={k: fields[k].default}), measure)())
        raise ValidationError.from_exception_data(
            type(self).__name__,
            [
                InitErrorDetails(
                    type=PydanticCustomError("planner_too_large", "{problem}", {"problem": problem}),
                    loc=(key,),
                    input=getattr(self, key),
                )
            ],
        )

    def parameters(self) -> int:
        """Trainable parameters of the network these sizes build (``lfhcp_data.planner.model``), counted
        without building it: the CNN, the scan and action embeddings, the encoder layers, the goal MLP
        and the head."""
        d, ff, outputs = self.embed_dim, self.feedforward, 2 * self.horizon
        goal, hidden, last = d // 4, ff // 2, d // 2
        channels = (1, *self.cnn_channels)
        cnn = sum((a * self.cnn_kernel + 1) * b for a, b in pairwise(channels))
        embeddings = (channels[-1] + 1) * d + 2 * d + 3 * d  # lidar_proj, lidar_norm, cmd_projection
        layer = 4 * d * d + 2 * d * ff + 9 * d + ff  # attention in and out, feed-forward, two norms
        head = (d + goal + 1) * hidden + (hidden + 1) * last + (last + 1) * outputs
        return cnn + embeddings + self.layers * layer + goal * goal + 4 * goal + head

    def training_bytes(self) -> int:
        """Estimated bytes of one training step: weights, gradients and Adam's two moments (4 floats a
        parameter), and for each of the batch_size x history transformer positions the activations
        autograd keeps (counted twice: backward holds their gradients too), the scan's copies and the
        CNN's gradient-free pass over every beam (unchunked on a GPU).

        Per position, in floats: the max-pooled features' receptive fields (2 Cn (R0 + sum C_i R_i),
        R_i the beams layer i's output spans), 12 embed_dim + 3 feedforward + 3 heads history per
        encoder layer, 5 embed_dim + 2 feedforward for the embeddings and head: within 6 % of the bytes torch's saved-tensor hooks count for the paper's and larger sizes.
        """
        d, ff, n = self.embed_dim, self.feedforward, len(self.cnn_channels)
        pad = self.cnn_kernel // 2
        spans = [1 + 2 * pad * (n - i) for i in range(n)]  # beams around the maximum, before layer i + 1
        receptive = (
            2 * self.cnn_channels[-1] * (spans[0] + sum(c * r for c, r in zip(self.cnn_channels, spans[1:])))
        )
        layer = 12 * d + 3 * ff + 3 * self.heads * self.history
        kept = receptive + self.layers * layer + 5 * d + 2 * ff
        per_position = 2 * kept + BEAMS * (4 + 3 * max(self.cnn_channels))
        return 4 * (4 * self.parameters() + self.batch_size * self.history * per_position)
