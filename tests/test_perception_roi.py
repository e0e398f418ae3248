"""The colour region of interest and its crop boxes, against the whole-image definition."""

import cv2
import numpy as np

from pbi.perception.features import ColourRoi, merge_overlapping, roi_boxes


def whole_image_mask(roi: ColourRoi, image):
    """The region of interest computed on the whole image, step by step as documented."""
    hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
    hue, sat, val = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    label = (((hue <= roi.red_hue_max) | (hue >= 180 - roi.red_hue_max))
             | ((hue >= roi.green_hue[0]) & (hue <= roi.green_hue[1])))
    m = (label & (sat >= roi.min_saturation) & (val >= roi.min_value)).astype(np.uint8)
    m = cv2.morphologyEx(m, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    keep = stats[:, cv2.CC_STAT_AREA] >= roi.min_area_px
    keep[0] = False
    m = keep[lab].astype(np.uint8)
    k = 2 * roi.grow_px + 1
    return cv2.dilate(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))).astype(bool)


def whole_image_boxes(roi, margin):
    """Boxes of the connected regions labelled on the whole image, grown, overlaps merged."""
    h, w = roi.shape
    n, _, stats, _ = cv2.connectedComponentsWithStats(roi.astype(np.uint8), connectivity=8)
    boxes = [[max(int(x) - margin, 0), max(int(y) - margin, 0), min(int(x + bw) + margin, w),
              min(int(y + bh) + margin, h)] for x, y, bw, bh, _ in stats[1:n]]
    return merge_overlapping(boxes)


def scene_image(rng, h=96, w=128):
    """Grey-blue background with red and green blobs of many sizes, some at the border."""
    img = np.zeros((h, w, 3), np.uint8)
    img[...] = (60, 70, 120)
    for _ in range(12):
        colour = (220, 30, 30) if rng.random() < 0.5 else (30, 200, 40)
        x, y = int(rng.integers(-4, w)), int(rng.integers(-4, h))
        r = int(rng.integers(1, 9))
        cv2.circle(img, (x, y), r, colour, -1)
    noise = rng.integers(-40, 40, img.shape)
    return np.clip(img.astype(int) + noise, 0, 255).astype(np.uint8)


def test_mask_equals_the_whole_image_computation():
    rng = np.random.default_rng(3)
    for roi in (ColourRoi(), ColourRoi(min_area_px=40), ColourRoi(grow_px=0),
                ColourRoi(grow_px=25)):
        for _ in range(10):
            img = scene_image(rng)
            m = roi.mask(img)
            assert m.dtype == bool and m.shape == img.shape[:2]
            assert np.array_equal(m, whole_image_mask(roi, img))


def test_mask_of_an_image_without_labels_is_empty():
    img = np.full((40, 50, 3), (60, 70, 120), np.uint8)
    assert not ColourRoi().mask(img).any()


def test_boxes_equal_the_whole_image_computation():
    rng = np.random.default_rng(4)
    for _ in range(10):
        roi = ColourRoi(grow_px=2).mask(scene_image(rng))
        for margin in (0, 5, 16):
            assert roi_boxes(roi, margin) == whole_image_boxes(roi, margin)
    assert roi_boxes(np.zeros((10, 10), bool), 3) == []
