#include "figure_png.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace mocap::apps {
namespace {

using analysis::Figure;

cv::Scalar ToScalar(const analysis::Colour& c) {
  return {1.0 * c.blue, 1.0 * c.green, 1.0 * c.red};
}
cv::Point ToPoint(const analysis::Pixel& p) { return {p.x, p.y}; }

struct Painter {
  cv::Mat* image;
  void operator()(const Figure::Polyline& l) const {
    std::vector<cv::Point> points;
    for (const analysis::Pixel& p : l.points) points.push_back(ToPoint(p));
    cv::polylines(*image, points, false, ToScalar(l.colour), l.thickness_px, cv::LINE_AA);
  }
  void operator()(const Figure::Line& l) const {
    cv::line(*image, ToPoint(l.from), ToPoint(l.to), ToScalar(l.colour), l.thickness_px);
  }
  void operator()(const Figure::Box& b) const {
    cv::rectangle(*image, ToPoint(b.corner), ToPoint(b.opposite), ToScalar(b.colour), cv::FILLED);
  }
  void operator()(const Figure::Text& t) const {
    cv::putText(*image, t.text, ToPoint(t.origin), cv::FONT_HERSHEY_SIMPLEX, t.scale,
                ToScalar(t.colour), 1, cv::LINE_AA);
  }
};

}  // namespace

bool WriteFigurePng(const Figure& figure, const std::string& path) {
  cv::Mat image(figure.height_px, figure.width_px, CV_8UC3, cv::Scalar(255, 255, 255));
  for (const Figure::Element& element : figure.elements) std::visit(Painter{&image}, element);
  return cv::imwrite(path, image);
}

}  // namespace mocap::apps
