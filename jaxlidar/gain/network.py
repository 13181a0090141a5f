"""The gain network: a fully convolutional network that scores every pose of a map by the share of
the still-uncovered cells it would add, trained on random maps only (beyond the paper).

Placement as a learned *constructive* policy (:mod:`jaxlidar.gain.construct`): one forward
pass per sensor scores all H W n_dirs poses of the map at once, and the sensor goes where the
score is highest. The network sees the map as two channels, free cells and free cells not yet
covered, so it needs no visibility table to score a pose; being convolutional, one set of
weights serves every map size. Its training signal is the exact marginal gain of every pose
(:mod:`jaxlidar.gain.data`), scaled by the state's largest, a regression over every
free cell and heading.

Architecture: a U-Net. ``widths[i]`` channels at 1 / 2^i of the map's resolution (two 3 x 3
convolutions a level, a stride-2 convolution down), the coarsest level joined by the map-wide
mean of its features (line of sight reaches across the whole map, further than any stack of
3 x 3 kernels), then back up by nearest-neighbour upsampling, each level concatenated with the
encoder's features of the same size, and a 1 x 1 convolution to n_dirs scores a cell. The
map's outside reads as obstacle (zero padding of the free channel).

Training (:func:`make_train`): Adam on minibatches of states drawn with replacement, each
turned by a random element of the square's symmetry group (flips and transposition, with the
headings permuted to match: line of sight, fields of view and so the gains are exactly
symmetric when n_dirs is a multiple of 4; ``tests/gain/test_network.py`` checks it).
``train(key, data)`` is pure, so seeds run as ``jax.jit(jax.vmap(train, in_axes=(0, None)))``.
"""

from __future__ import annotations

import dataclasses

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import struct

from jaxlidar.gain.data import GainData
from jaxlidar.validation import check_int, check_real


@dataclasses.dataclass(frozen=True)
class GainNetConfig:
    """widths: channels per resolution level (full, half, quarter, ...); n_dirs headings (a
    multiple of 4: the symmetry augmentation permutes them by quarter turns); lr Adam's step
    size; batch states a step; steps Adam steps; log_every: the loss curve's one mean per that
    many steps."""

    widths: tuple[int, ...] = (16, 32, 64, 64)
    n_dirs: int = 24
    lr: float = 1e-3
    batch: int = 8
    steps: int = 2_000
    log_every: int = 50

    def __post_init__(self):
        if not (
            isinstance(self.widths, tuple)
            and self.widths
            and all(isinstance(c, (int, np.integer)) and not isinstance(c, bool) and c >= 1 for c in self.widths)
        ):
            raise ValueError(f"widths must be a non-empty tuple of positive ints, got {self.widths!r}")
        fields = dict(
            widths=tuple(int(c) for c in self.widths),
            n_dirs=check_int(self.n_dirs, "n_dirs", 4),
            lr=check_real(self.lr, "lr", 0.0, 1.0, low_open=True),
            batch=check_int(self.batch, "batch", 1),
            steps=check_int(self.steps, "steps", 1),
        )
        fields["log_every"] = check_int(self.log_every, "log_every", 1, fields["steps"])
        for name, value in fields.items():  # plain Python numbers (the config goes into JSON metadata)
            object.__setattr__(self, name, value)
        if self.n_dirs % 4:
            raise ValueError(f"n_dirs must be a multiple of 4 (quarter-turn symmetry), got {self.n_dirs}")
        if self.steps % self.log_every:
            raise ValueError(f"steps ({self.steps}) must be a multiple of log_every ({self.log_every})")


def trained_for(steps: int) -> GainNetConfig:
    """The default network trained for ``steps`` Adam steps, its loss logged every 100 steps when
    they divide ``steps`` (else once): the configuration ``experiments.learned`` and the sweep train."""
    return GainNetConfig(steps=steps, log_every=100 if steps % 100 == 0 else steps)


def patches(x: jax.Array, stride: int = 1) -> jax.Array:
    """[..., H', W', 9 C]: the 3 x 3 neighbourhood of every ``stride``-th cell of ``x`` [..., H, W,
    C] (zero outside the map), H' = ceil(H / stride): a 3 x 3 convolution is then one matmul."""
    h, w = x.shape[-3:-1]
    x = jnp.pad(x, [(0, 0)] * (x.ndim - 3) + [(1, 1), (1, 1), (0, 0)])
    return jnp.concatenate(
        [x[..., i : i + h : stride, j : j + w : stride, :] for i in range(3) for j in range(3)], axis=-1
    )


class Conv3x3(nn.Module):
    """A 3 x 3 convolution (zero padding, ``stride``), its kernel float32[9 C, features] in the
    order of :func:`patches`. Training runs it as patches and one matmul: XLA's CPU convolutions
    run their gradients 20x slower inside a loop (jax-ml/jax#12868), and training is a loop.
    ``native`` runs the same kernel as XLA's convolution, faster outside loops (placement); the
    two agree to float rounding."""

    features: int
    stride: int = 1
    native: bool = False

    @nn.compact
    def __call__(self, x):
        c = x.shape[-1]
        kernel = self.param("kernel", nn.initializers.lecun_normal(), (9 * c, self.features))
        bias = self.param("bias", nn.initializers.zeros, (self.features,))
        if not self.native:
            return patches(x, self.stride) @ kernel + bias
        lead = x.shape[:-3]
        y = jax.lax.conv_general_dilated(
            x.reshape((-1,) + x.shape[-3:]),
            kernel.reshape(3, 3, c, self.features),
            (self.stride, self.stride),
            [(1, 1), (1, 1)],
            dimension_numbers=("NHWC", "HWIO", "NHWC"),
        )
        return y.reshape(lead + y.shape[1:]) + bias


class GainNet(nn.Module):
    """float32[..., H, W, 2] (free, free and uncovered) -> float32[..., H, W, n_dirs] pose scores."""

    widths: tuple[int, ...]
    n_dirs: int
    native: bool = False  # Conv3x3's XLA convolution (placement) instead of its matmul (training)

    @nn.compact
    def __call__(self, x):
        skips = []
        for level, width in enumerate(self.widths):
            if level:
                x = nn.relu(Conv3x3(width, stride=2, native=self.native)(x))
            x = nn.relu(Conv3x3(width, native=self.native)(x))
            x = nn.relu(Conv3x3(width, native=self.native)(x))
            skips.append(x)
        context = jnp.broadcast_to(x.mean(axis=(-3, -2), keepdims=True), x.shape)
        x = nn.relu(nn.Dense(self.widths[-1])(jnp.concatenate([x, context], axis=-1)))
        for skip, width in zip(reversed(skips[:-1]), reversed(self.widths[:-1])):
            x = upsample(x, skip.shape[-3:-1])
            x = nn.relu(Conv3x3(width, native=self.native)(jnp.concatenate([x, skip], axis=-1)))
            x = nn.relu(Conv3x3(width, native=self.native)(x))
        return nn.Dense(self.n_dirs)(x)


def upsample(x: jax.Array, shape: tuple[int, int]) -> jax.Array:
    """``x`` [..., h, w, C] repeated 2 x 2, cut to ``shape`` (H, W) (h = ceil(H / 2))."""
    x = jnp.repeat(jnp.repeat(x, 2, axis=-3), 2, axis=-2)
    return x[..., : shape[0], : shape[1], :]


def network(config: GainNetConfig, native: bool = False) -> GainNet:
    return GainNet(widths=config.widths, n_dirs=config.n_dirs, native=native)


def features(grid, covered) -> jax.Array:
    """float32[..., H, W, 2]: the network's input, free cells and free cells not yet covered."""
    free = ~jnp.asarray(grid, bool)
    return jnp.stack([free, free & ~jnp.asarray(covered, bool)], axis=-1).astype(jnp.float32)


def init_net(key: jax.Array, config: GainNetConfig, shape: tuple[int, int] = (60, 60)):
    """The network's initial parameters (the same for every map size; ``shape`` only traces it)."""
    return network(config).init(key, jnp.zeros((1,) + tuple(shape) + (2,), jnp.float32))


def scores(net_params, config: GainNetConfig, grid, covered, native: bool = False) -> jax.Array:
    """float32[..., H, W, n_dirs]: the network's score of every pose given what is ``covered``
    (``native``: through XLA's convolutions, see :class:`Conv3x3`)."""
    return network(config, native).apply(net_params, features(grid, covered))


@struct.dataclass
class GainTrainState:
    net_params: dict
    opt_state: optax.OptState


@struct.dataclass
class GainTrainResult:
    """net_params: the trained network; loss float32[steps // log_every]: the mean training loss
    of each ``log_every`` steps."""

    net_params: dict
    loss: jax.Array


def symmetry(x: jax.Array, flips: jax.Array, n_dirs: int, headings: bool) -> jax.Array:
    """``x`` [H, W, ...] (H == W) turned by the symmetry ``flips`` bool[3] = (flip rows, flip
    columns, transpose), applied in that order; with ``headings`` the last axis is n_dirs
    headings and is permuted to match (a heading of bearing b becomes -b, 180 - b, 90 - b)."""
    d = jnp.arange(n_dirs)
    x = jnp.where(flips[0], x[::-1], x)
    if headings:
        x = jnp.where(flips[0], x[..., (-d) % n_dirs], x)
    x = jnp.where(flips[1], x[:, ::-1], x)
    if headings:
        x = jnp.where(flips[1], x[..., (n_dirs // 2 - d) % n_dirs], x)
    xt = jnp.swapaxes(x, 0, 1)
    if headings:
        xt = xt[..., (n_dirs // 4 - d) % n_dirs]
    return jnp.where(flips[2], xt, x)


def loss_fn(net_params, config: GainNetConfig, grids, covered, target) -> jax.Array:
    """The mean squared error of the scores against the scaled gains over free cells and headings."""
    pred = scores(net_params, config, grids, covered)
    free = (~grids)[..., None]
    return jnp.sum(jnp.where(free, (pred - target) ** 2, 0.0)) / (jnp.sum(free) * config.n_dirs)


def check_batches(data: GainData, config: GainNetConfig) -> None:
    """ValueError unless ``data`` holds N >= 1 square maps with their covers and n_dirs gains."""
    g = tuple(data.grids.shape)
    if len(g) != 3 or g[0] < 1 or g[1] != g[2]:
        raise ValueError(
            f"data.grids must be bool[N, H, H] with N >= 1 (square maps: the transposition symmetry), got shape {g}"
        )
    if tuple(data.covered.shape) != g:
        raise ValueError(f"data.covered must have the grids' shape {g}, got {tuple(data.covered.shape)}")
    if tuple(data.gains.shape) != g + (config.n_dirs,):
        raise ValueError(
            f"data.gains must be [N, H, W, n_dirs] = {g + (config.n_dirs,)}, got {tuple(data.gains.shape)}"
        )


def make_train(config: GainNetConfig):
    """``train(key, data: GainData) -> GainTrainResult``: pure; one key a run."""
    optimizer = optax.adam(config.lr)

    def draw(key, data: GainData):
        k_idx, k_sym = jax.random.split(key)
        idx = jax.random.randint(k_idx, (config.batch,), 0, data.grids.shape[0])
        flips = jax.random.bernoulli(k_sym, 0.5, (config.batch, 3))
        turn = jax.vmap(symmetry, in_axes=(0, 0, None, None))
        return (
            turn(data.grids[idx], flips, config.n_dirs, False),
            turn(data.covered[idx], flips, config.n_dirs, False),
            turn(data.gains[idx].astype(jnp.float32), flips, config.n_dirs, True),
        )

    def step(state: GainTrainState, key, data):
        batch = draw(key, data)
        loss, grad = jax.value_and_grad(loss_fn)(state.net_params, config, *batch)
        updates, opt_state = optimizer.update(grad, state.opt_state, state.net_params)
        return GainTrainState(optax.apply_updates(state.net_params, updates), opt_state), loss

    def train(key: jax.Array, data: GainData) -> GainTrainResult:
        check_batches(data, config)
        # phase 1: initial network and optimiser
        k_init, k_steps = jax.random.split(key)
        net_params = init_net(k_init, config, data.grids.shape[-2:])
        state = GainTrainState(net_params, optimizer.init(net_params))
        # phase 2: Adam steps, one minibatch key a step; the loss logged as means over log_every steps
        keys = jax.random.split(k_steps, config.steps)
        keys = keys.reshape((config.steps // config.log_every, config.log_every) + keys.shape[1:])

        def chunk(state, chunk_keys):
            state, losses = jax.lax.scan(lambda s, k: step(s, k, data), state, chunk_keys)
            return state, losses.mean()

        state, loss = jax.lax.scan(chunk, state, keys)
        return GainTrainResult(net_params=state.net_params, loss=loss)

    return train
