"""`python -m bt_interp ...` is `btrun ...`."""

from .cli import main

if __name__ == "__main__":
    main(prog_name="btrun")
