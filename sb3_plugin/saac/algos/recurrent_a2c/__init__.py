"""``saac.RecurrentA2C``: synchronous batched A2C with an LSTM, for the A3C-LSTM family."""

from saac.algos.recurrent_a2c.recurrent_a2c import RecurrentA2C, SequenceBuffer

__all__ = ["RecurrentA2C", "SequenceBuffer"]
