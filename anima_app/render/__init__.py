"""Rendering with moderngl: one path for a GLFW window or a headless EGL framebuffer."""
