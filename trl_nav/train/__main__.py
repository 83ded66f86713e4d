"""``python -m trl_nav.train RECIPE [--resume] [key=value ...]``."""

from trl_nav.cli import main

if __name__ == "__main__":
    main(["train", *__import__("sys").argv[1:]])
