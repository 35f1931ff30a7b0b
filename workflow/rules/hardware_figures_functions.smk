# The input, params and resources functions of the hardware_figures rules (hardware_figures.smk, which includes this file).


def hardware_outputs(wildcards):
    """The hardware rules' outputs and their figures (HARDWARE_OUTPUTS of hardware.smk, HARDWARE_FIGURES
    of hardware_figures.smk) unless backend is none."""
    return [] if HARDWARE_BACKEND == "none" else [*HARDWARE_OUTPUTS, *HARDWARE_FIGURES]
