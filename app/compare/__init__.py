"""Images to verdicts: fuzzy pixel comparison and diff pictures (diff), the HTML failure report
(report), golden images with measured tolerances (goldens), and GL-against-reference agreement
(agreement). Nothing here renders: it takes (H, W, 4) uint8 RGBA arrays, first row = top."""
