"""The web back end: a scene in, one self-contained WebGL2 page out (page.py, page.html, page.js)."""
from .page import MAX_PAGE_BYTES, PageError, build_page, page_data

__all__ = ["MAX_PAGE_BYTES", "PageError", "build_page", "page_data"]
