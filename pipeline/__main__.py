import gc

from pipeline.cli import main

status = main()
# The collector would walk every object that the libraries loaded once more at exit
# (numba's compiled functions among them: 0.2 s a stage); there is nothing left to free.
gc.freeze()
raise SystemExit(status)
