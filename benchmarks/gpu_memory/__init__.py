"""GPU memory of the preview per layout, its frame time and error, OpenVDB at equal error, .blend size."""
