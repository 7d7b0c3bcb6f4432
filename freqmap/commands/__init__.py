"""CLI command groups. Each module defines ``register(app)``; ``freqmap.cli`` lists them."""
