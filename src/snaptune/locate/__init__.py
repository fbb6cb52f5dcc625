"""Locate stage: find the aortic root in a whole CT without user input (automatic ROI).

A small fully convolutional network looks at the scan resampled to 4 mm (LPS axes, any
stored orientation) and predicts a heat map of the root centre — the centre of the labels'
bounding box, the point the snap crop is centred on in training. See :mod:`.locator`.
"""

from .locator import Localisation, NoHeartError, load_locator, locate_root

__all__ = ["Localisation", "NoHeartError", "load_locator", "locate_root"]
