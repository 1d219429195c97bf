# The SVG chart writer (ticks, legend, bands, stacked panels, heat maps).
add_library(seedsim_plot svg_chart.cc)
seedsim_component(seedsim_plot)
seedsim_test(svg_chart_test SOURCES svg_chart_test.cc LIBS seedsim_plot LABELS plot)
